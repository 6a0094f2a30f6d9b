//! H.264 specifics of a rebuild: proving the reference's setup by decoding
//! in-process, and the slices' picture order counts.

use rust_h264::decoder::OrderedDecoder;
use rust_h264::nal::{NalUnitType, parse_avcc, parse_avcc_config};

use super::order::{OrderKey, order_count_msb};
use super::proof::{PROVING_FRAMES, Proof, unfit};
use super::reference::ReferenceVideo;
use super::scan::VideoSample;
use crate::source::ByteSource;

/// Whether the reference's parameter sets decode the recovered video: each
/// of the first [`PROVING_FRAMES`] access units from the first keyframe must
/// decode and give a picture. A reference from another mode of the camera
/// (another size, profile or parameter-set id) parses a few slices and then
/// fails or gives nothing, and a movie rebuilt with it would not play; bytes
/// of another track taken for a frame fail too.
pub fn prove(
    source: &dyn ByteSource,
    video: &[VideoSample],
    reference: &ReferenceVideo,
) -> Result<Proof, String> {
    let config = parse_avcc_config(&reference.config).map_err(|e| unfit(e.to_string()))?;
    let mut decoder = OrderedDecoder::new();
    for nal in config.sps_nals.iter().chain(&config.pps_nals) {
        decoder
            .decode_nal(nal)
            .map_err(|e| unfit(format!("its parameter sets: {e:?}")))?;
    }
    let first = video.iter().position(|v| v.keyframe).unwrap_or(0);
    let proving = &video[first..video.len().min(first + PROVING_FRAMES)];
    let (mut pictures, mut failures) = (0usize, Vec::new());
    for (k, sample) in proving.iter().enumerate() {
        let bytes = source
            .read_range(sample.offset, u64::from(sample.size))
            .map_err(|e| unfit(e.to_string()))?;
        for nal in parse_avcc(&bytes, config.length_size) {
            let decoded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                decoder.decode_nal(&nal).map(|out| out.len())
            }));
            match decoded {
                Ok(Ok(n)) => pictures += n,
                Ok(Err(e)) => failures.push(format!(
                    "video frame {} (at byte {}): {e:?}",
                    first + k + 1,
                    sample.offset
                )),
                Err(_) => {
                    return Err(unfit(format!(
                        "the decoder failed on video frame {} (at byte {})",
                        first + k + 1,
                        sample.offset
                    )));
                }
            }
        }
    }
    pictures += decoder.flush().len();
    if pictures < proving.len() || !failures.is_empty() {
        return Err(unfit(format!(
            "{} access units decoded to {pictures} pictures{}",
            proving.len(),
            failures.first().map_or(String::new(), |f| format!(
                " ({} failed; the first, {f})",
                failures.len()
            ))
        )));
    }
    Ok(Proof::Decoded {
        pictures,
        of: proving.len(),
        by: "the built-in H.264 decoder",
    })
}

/// Whether a picture's first slice (its NAL unit, header included, perhaps
/// cut short after the slice header) reads with the reference's first SPS
/// and PPS: for the scan, to take an access unit found after bytes of
/// another track. Nothing reads when the parameter sets do not.
pub fn slice_reader(reference: &ReferenceVideo) -> impl Fn(&[u8]) -> bool + use<> {
    let sets = parse_avcc_config(&reference.config)
        .ok()
        .and_then(|config| {
            let sps = rust_h264::sps::parse_sps(&config.sps_nals.first()?.rbsp).ok()?;
            let pps = rust_h264::pps::parse_pps(&config.pps_nals.first()?.rbsp, Some(&sps)).ok()?;
            Some((sps, pps))
        });
    move |nal| {
        let Some((sps, pps)) = &sets else {
            return false;
        };
        let mut framed = (nal.len() as u32).to_be_bytes().to_vec();
        framed.extend_from_slice(nal);
        // Another track's bytes are anything: a panic in the parser is a
        // header that does not read.
        std::panic::catch_unwind(|| {
            parse_avcc(&framed, 4).first().is_some_and(|unit| {
                matches!(
                    unit.nal_unit_type,
                    NalUnitType::Slice | NalUnitType::SliceIdr
                ) && rust_h264::slice::parse_slice_header(
                    &unit.rbsp,
                    sps,
                    pps,
                    unit.nal_unit_type,
                    unit.nal_ref_idc,
                )
                .is_ok()
            })
        })
        .unwrap_or(false)
    }
}

/// Each access unit's display-order key from its first slice's picture
/// order count (`pic_order_cnt_type` 0, the one B-frames use; types 1 and 2
/// are shown in decode order). `None` when the reference's parameter sets
/// or a slice header cannot be read.
pub fn order_keys(
    source: &dyn ByteSource,
    video: &[VideoSample],
    reference: &ReferenceVideo,
) -> Option<Vec<OrderKey>> {
    let config = parse_avcc_config(&reference.config).ok()?;
    let sps = rust_h264::sps::parse_sps(&config.sps_nals.first()?.rbsp).ok()?;
    let pps = rust_h264::pps::parse_pps(&config.pps_nals.first()?.rbsp, Some(&sps)).ok()?;
    if sps.pic_order_cnt_type != 0 {
        return None;
    }
    let max_lsb = 1i64 << (sps.log2_max_pic_order_cnt_lsb_minus4 + 4);
    let (mut prev, mut sequence) = ((0i64, 0i64), 0usize);
    let mut keys = Vec::with_capacity(video.len());
    for sample in video {
        let bytes = source
            .read_range(sample.offset, u64::from(sample.size))
            .ok()?;
        let nals = parse_avcc(&bytes, config.length_size);
        let slice = nals
            .iter()
            .find(|n| matches!(n.nal_unit_type, NalUnitType::Slice | NalUnitType::SliceIdr))?;
        let (header, _) = rust_h264::slice::parse_slice_header(
            &slice.rbsp,
            &sps,
            &pps,
            slice.nal_unit_type,
            slice.nal_ref_idc,
        )
        .ok()?;
        if slice.nal_unit_type == NalUnitType::SliceIdr {
            prev = (0, 0);
            sequence += 1;
        }
        let lsb = i64::from(header.pic_order_cnt_lsb);
        let msb = order_count_msb(lsb, prev, max_lsb);
        if slice.nal_ref_idc != 0 {
            prev = (msb, lsb);
        }
        keys.push((sequence, msb + lsb));
    }
    Some(keys)
}
