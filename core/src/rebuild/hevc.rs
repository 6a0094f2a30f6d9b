//! HEVC specifics of a rebuild: the few header fields the display order
//! needs (H.265 7.3.2.2, 7.3.2.3 and 7.3.6: the SPS up to its picture order
//! count length, the PPS's slice-header flags, each picture's first slice up
//! to its `slice_pic_order_cnt_lsb`), the picture order count rules (8.3.1),
//! and proving the reference's setup.
//!
//! No crate exposes these fields: `hevc_parser` parses them but keeps them
//! private (and counts in `u64`, which a wrap backwards underflows), so the
//! prefixes are read here with `bitreader`.

use std::collections::HashMap;
use std::io::Write as _;
use std::process::{Command, Stdio};

use bitreader::BitReader;

use super::order::{OrderKey, order_count_msb};
use super::proof::{PROVING_FRAMES, Proof, unfit};
use super::reference::ReferenceVideo;
use super::scan::VideoSample;
use crate::media::ffmpeg::find_ffmpeg;
use crate::source::ByteSource;

const VPS: u8 = 32;
const SPS: u8 = 33;
const PPS: u8 = 34;

/// What a sequence parameter set says that the rebuild needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Sps {
    id: u32,
    /// The size shown (inside the conformance window).
    width: u32,
    height: u32,
    separate_colour_plane: bool,
    log2_max_poc_lsb: u8,
}

/// What a picture parameter set says about its slices' headers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Pps {
    sps_id: u32,
    output_flag_present: bool,
    extra_slice_header_bits: u8,
}

/// The first slice of a picture, as far as its picture order count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct SliceStart {
    slice_type: u32,
    poc_lsb: i64,
    max_lsb: i64,
}

/// A NAL unit's payload without its two header bytes and with its emulation
/// prevention bytes (the 3 of each `00 00 03`) taken out.
fn rbsp(nal: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(nal.len());
    let mut zeros = 0;
    for &b in nal.iter().skip(2) {
        if zeros >= 2 && b == 3 {
            zeros = 0;
            continue;
        }
        zeros = if b == 0 { zeros + 1 } else { 0 };
        out.push(b);
    }
    out
}

/// An unsigned Exp-Golomb code, `ue(v)`.
fn ue(bits: &mut BitReader<'_>) -> Option<u32> {
    let mut zeros = 0u8;
    while !bits.read_bool().ok()? {
        zeros += 1;
        if zeros > 31 {
            return None;
        }
    }
    let rest = if zeros == 0 {
        0
    } else {
        bits.read_u64(zeros).ok()?
    };
    u32::try_from((1u64 << zeros) - 1 + rest).ok()
}

fn nal_type(nal: &[u8]) -> Option<u8> {
    nal.first().map(|b| b >> 1 & 0x3f)
}

fn parse_sps(nal: &[u8]) -> Option<Sps> {
    let payload = rbsp(nal);
    let mut bits = BitReader::new(&payload);
    bits.skip(4).ok()?; // sps_video_parameter_set_id
    let sub_layers = bits.read_u8(3).ok()?;
    bits.skip(1).ok()?; // sps_temporal_id_nesting_flag
    // profile_tier_level(1, sps_max_sub_layers_minus1): the general part,
    // then which sub-layers carry a profile and a level.
    bits.skip(96).ok()?;
    let mut present = Vec::with_capacity(usize::from(sub_layers));
    for _ in 0..sub_layers {
        present.push((bits.read_bool().ok()?, bits.read_bool().ok()?));
    }
    if sub_layers > 0 {
        bits.skip(2 * u64::from(8 - sub_layers)).ok()?;
    }
    for (profile, level) in present {
        bits.skip(if profile { 88 } else { 0 } + if level { 8 } else { 0 })
            .ok()?;
    }
    let id = ue(&mut bits)?;
    let chroma_format = ue(&mut bits)?;
    let separate_colour_plane = chroma_format == 3 && bits.read_bool().ok()?;
    let (mut width, mut height) = (ue(&mut bits)?, ue(&mut bits)?);
    if bits.read_bool().ok()? {
        // The conformance window, in chroma samples: the size shown.
        let (sub_width, sub_height) = match chroma_format {
            1 => (2, 2),
            2 => (2, 1),
            _ => (1, 1),
        };
        let mut offset = || ue(&mut bits).map(u64::from);
        let (left, right, top, bottom) = (offset()?, offset()?, offset()?, offset()?);
        let crop = |size: u32, a: u64, b: u64, sub: u64| {
            u32::try_from(u64::from(size).saturating_sub((a + b) * sub)).unwrap_or(0)
        };
        width = crop(width, left, right, sub_width);
        height = crop(height, top, bottom, sub_height);
    }
    ue(&mut bits)?; // bit_depth_luma_minus8
    ue(&mut bits)?; // bit_depth_chroma_minus8
    let log2_max_poc_lsb = ue(&mut bits)?.checked_add(4).filter(|l| *l <= 16)? as u8;
    (id <= 15 && chroma_format <= 3).then_some(Sps {
        id,
        width,
        height,
        separate_colour_plane,
        log2_max_poc_lsb,
    })
}

fn parse_pps(nal: &[u8]) -> Option<(u32, Pps)> {
    let payload = rbsp(nal);
    let mut bits = BitReader::new(&payload);
    let id = ue(&mut bits)?;
    let sps_id = ue(&mut bits)?;
    bits.skip(1).ok()?; // dependent_slice_segments_enabled_flag
    let output_flag_present = bits.read_bool().ok()?;
    let extra_slice_header_bits = bits.read_u8(3).ok()?;
    (id <= 63 && sps_id <= 15).then_some((
        id,
        Pps {
            sps_id,
            output_flag_present,
            extra_slice_header_bits,
        },
    ))
}

/// The parameter sets in force, by id: the reference's, then any the
/// recording carries in its own access units.
#[derive(Debug, Default)]
struct ParameterSets {
    sps: HashMap<u32, Sps>,
    pps: HashMap<u32, Pps>,
}

impl ParameterSets {
    fn of(reference: &ReferenceVideo) -> Self {
        let mut sets = Self::default();
        for nal in &reference.parameter_sets {
            sets.add(nal);
        }
        sets
    }

    fn add(&mut self, nal: &[u8]) {
        match nal_type(nal) {
            Some(SPS) => {
                if let Some(sps) = parse_sps(nal) {
                    self.sps.insert(sps.id, sps);
                }
            }
            Some(PPS) => {
                if let Some((id, pps)) = parse_pps(nal) {
                    self.pps.insert(id, pps);
                }
            }
            _ => {}
        }
    }

    /// A picture's first slice segment header, as far as its picture order count.
    fn slice_start(&self, nal: &[u8]) -> Result<SliceStart, String> {
        let kind = nal_type(nal).unwrap_or(0);
        let payload = rbsp(nal);
        let mut bits = BitReader::new(&payload);
        let short = || "the slice header is cut short".to_owned();
        if !bits.read_bool().map_err(|_| short())? {
            return Err("the access unit does not begin with a picture's first slice".into());
        }
        if (16..=23).contains(&kind) {
            bits.skip(1).map_err(|_| short())?; // no_output_of_prior_pics_flag
        }
        let pps_id = ue(&mut bits).ok_or_else(short)?;
        let pps = self
            .pps
            .get(&pps_id)
            .ok_or_else(|| format!("it names picture parameter set {pps_id}, which is not set"))?;
        let sps = self.sps.get(&pps.sps_id).ok_or_else(|| {
            format!(
                "its picture parameter set names sequence parameter set {}, which is not set",
                pps.sps_id
            )
        })?;
        bits.skip(u64::from(pps.extra_slice_header_bits))
            .map_err(|_| short())?;
        let slice_type = ue(&mut bits).ok_or_else(short)?;
        if slice_type > 2 {
            return Err(format!("slice_type {slice_type} (only 0, 1, 2 exist)"));
        }
        let skip = u64::from(pps.output_flag_present) + 2 * u64::from(sps.separate_colour_plane);
        bits.skip(skip).map_err(|_| short())?;
        let poc_lsb = if matches!(kind, 19 | 20) {
            0
        } else {
            bits.read_u32(sps.log2_max_poc_lsb).map_err(|_| short())?
        };
        Ok(SliceStart {
            slice_type,
            poc_lsb: i64::from(poc_lsb),
            max_lsb: 1i64 << sps.log2_max_poc_lsb,
        })
    }
}

/// The NAL units of an access unit, each without its length prefix.
fn nal_units(bytes: &[u8], length_size: usize) -> Vec<&[u8]> {
    let mut out = Vec::new();
    let mut at = 0usize;
    while let Some(prefix) = bytes.get(at..at + length_size) {
        let length = prefix
            .iter()
            .fold(0usize, |v, &b| (v << 8) | usize::from(b));
        let Some(nal) = bytes.get(at + length_size..at + length_size + length) else {
            break;
        };
        out.push(nal);
        at += length_size + length;
    }
    out
}

/// Whether a picture's first slice segment (its NAL unit, header included,
/// perhaps cut short after the slice header) reads with the reference's
/// parameter sets: for the scan, to take an access unit found after bytes of
/// another track.
pub fn slice_reader(reference: &ReferenceVideo) -> impl Fn(&[u8]) -> bool + use<> {
    let sets = ParameterSets::of(reference);
    move |nal| sets.slice_start(nal).is_ok()
}

/// Each access unit's display-order key (8.3.1): an IDR or BLA, and the
/// first picture (which starts the sequence), reset the count; any other
/// picture takes its most significant part from the previous picture of
/// temporal layer 0 that is neither a leading picture nor a sub-layer
/// non-reference one. `None` when a header cannot be read.
pub fn order_keys(
    source: &dyn ByteSource,
    video: &[VideoSample],
    reference: &ReferenceVideo,
) -> Option<Vec<OrderKey>> {
    let mut sets = ParameterSets::of(reference);
    let (mut prev, mut sequence) = ((0i64, 0i64), 0usize);
    let mut keys = Vec::with_capacity(video.len());
    for sample in video {
        let bytes = source
            .read_range(sample.offset, u64::from(sample.size))
            .ok()?;
        let nals = nal_units(&bytes, reference.length_size);
        for nal in &nals {
            sets.add(nal);
        }
        let slice = nals.iter().find(|n| nal_type(n).is_some_and(|t| t <= 31))?;
        let kind = nal_type(slice)?;
        let temporal_id_plus1 = slice.get(1)? & 7;
        let start = sets.slice_start(slice).ok()?;
        let resets = matches!(kind, 16..=20) || keys.is_empty();
        let msb = if resets {
            sequence += 1;
            0
        } else {
            order_count_msb(start.poc_lsb, prev, start.max_lsb)
        };
        let leading = matches!(kind, 6..=9);
        let sub_layer_non_reference = kind <= 14 && kind % 2 == 0;
        if temporal_id_plus1 == 1 && !leading && !sub_layer_non_reference {
            prev = (msb, start.poc_lsb);
        }
        keys.push((sequence, msb + start.poc_lsb));
    }
    Some(keys)
}

/// Whether the reference's setup fits the recovered video. Parameter sets the
/// recording carries itself must be the reference's; each of the first
/// [`PROVING_FRAMES`] access units from the first keyframe must begin with a
/// first slice whose header reads with them; and, when ffmpeg is on PATH,
/// each must decode with it stopping at the first error
/// (`-err_detect explode -xerror`: a reference from another mode decodes a
/// few pictures, then fails). Without ffmpeg the proof is the headers alone,
/// and says so.
pub fn prove(
    source: &dyn ByteSource,
    video: &[VideoSample],
    reference: &ReferenceVideo,
) -> Result<Proof, String> {
    let first = video.iter().position(|v| v.keyframe).unwrap_or(0);
    let proving = &video[first..video.len().min(first + PROVING_FRAMES)];
    let mut sets = ParameterSets::of(reference);
    let mut stream = Vec::new();
    for nal in &reference.parameter_sets {
        annex_b(&mut stream, nal);
    }
    for (k, sample) in proving.iter().enumerate() {
        let place = || format!("video frame {} (at byte {})", first + k + 1, sample.offset);
        let bytes = source
            .read_range(sample.offset, u64::from(sample.size))
            .map_err(|e| unfit(format!("{}: {e}", place())))?;
        let nals = nal_units(&bytes, reference.length_size);
        for nal in &nals {
            annex_b(&mut stream, nal);
            if matches!(nal_type(nal), Some(VPS..=PPS)) {
                own_set_matches(nal, reference)
                    .map_err(|why| unfit(format!("{}: {why}", place())))?;
                sets.add(nal);
            }
        }
        let slice = nals
            .iter()
            .find(|n| nal_type(n).is_some_and(|t| t <= 31))
            .ok_or_else(|| unfit(format!("{} holds no slice", place())))?;
        sets.slice_start(slice)
            .map_err(|why| unfit(format!("{}: {why}", place())))?;
    }
    let Some(ffmpeg) = find_ffmpeg() else {
        return Ok(Proof::HeadersOnly {
            of: proving.len(),
            why: "no ffmpeg on PATH to decode HEVC",
        });
    };
    let pictures = ffmpeg_pictures(&ffmpeg, stream).map_err(unfit)?;
    if pictures < proving.len() {
        return Err(unfit(format!(
            "ffmpeg decoded {pictures} of its first {} access units before an error",
            proving.len()
        )));
    }
    Ok(Proof::Decoded {
        pictures,
        of: proving.len(),
        by: "ffmpeg",
    })
}

/// A parameter set the recording carries: the reference's own, or one of
/// the same id that says the same size.
fn own_set_matches(nal: &[u8], reference: &ReferenceVideo) -> Result<(), String> {
    if reference.parameter_sets.iter().any(|p| p[..] == *nal) || nal_type(nal) != Some(SPS) {
        return Ok(());
    }
    let Some(own) = parse_sps(nal) else {
        return Err("the recording's own sequence parameter set cannot be read".into());
    };
    let theirs = reference
        .parameter_sets
        .iter()
        .filter(|p| nal_type(p) == Some(SPS))
        .filter_map(|p| parse_sps(p))
        .find(|s| s.id == own.id);
    match theirs {
        Some(r) if (r.width, r.height) != (own.width, own.height) => Err(format!(
            "the recording's own sequence parameter set says {}×{}, the reference's {}×{}",
            own.width, own.height, r.width, r.height
        )),
        Some(r) if r != own => Err(format!(
            "the recording's own sequence parameter set {} differs from the reference's \
             (picture order counts of {} bits against {})",
            own.id, own.log2_max_poc_lsb, r.log2_max_poc_lsb
        )),
        Some(_) => Ok(()),
        None => Err(format!(
            "the recording's own sequence parameter set {} is not among the reference's",
            own.id
        )),
    }
}

fn annex_b(stream: &mut Vec<u8>, nal: &[u8]) {
    stream.extend_from_slice(&[0, 0, 0, 1]);
    stream.extend_from_slice(nal);
}

/// How many pictures ffmpeg decodes from an Annex B stream before its first error.
fn ffmpeg_pictures(ffmpeg: &std::path::Path, stream: Vec<u8>) -> Result<usize, String> {
    let mut child = Command::new(ffmpeg)
        .args([
            "-hide_banner",
            "-loglevel",
            "error",
            "-err_detect",
            "+explode",
        ])
        .args([
            "-xerror", "-f", "hevc", "-i", "pipe:0", "-f", "framemd5", "pipe:1",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", ffmpeg.display()))?;
    let mut stdin = child.stdin.take();
    // Fed from a thread, so ffmpeg's output never fills its pipe while we write.
    let feeder = std::thread::spawn(move || {
        if let Some(pipe) = stdin.as_mut() {
            // ffmpeg stopping early closes the pipe: what it decoded is the answer.
            let _ = pipe.write_all(&stream);
        }
    });
    let output = child
        .wait_with_output()
        .map_err(|e| format!("ffmpeg: {e}"))?;
    let _ = feeder.join();
    Ok(String::from_utf8_lossy(&output.stdout)
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .count())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_golomb_codes_and_emulation_prevention_are_read() {
        // 1, 010, 011, 00100: 0, 1, 2, 3.
        let bytes = [0b1010_0110, 0b0100_0000];
        let mut bits = BitReader::new(&bytes);
        let codes: Vec<u32> = (0..4).map(|_| ue(&mut bits).unwrap()).collect();
        assert_eq!(codes, vec![0, 1, 2, 3]);
        assert_eq!(
            rbsp(&[0x40, 0x01, 0, 0, 3, 1, 0, 0, 3]),
            vec![0, 0, 1, 0, 0]
        );
        // 32 leading zeros are no code.
        assert_eq!(ue(&mut BitReader::new(&[0, 0, 0, 0, 0xff])), None);
    }

    #[test]
    fn bad_parameter_sets_are_refused_not_trusted() {
        assert_eq!(parse_sps(&[0x42, 0x01]), None);
        assert_eq!(parse_sps(&[0x42, 0x01, 0xff, 0xff, 0xff]), None);
        assert_eq!(parse_pps(&[0x44, 0x01]), None);
        let sets = ParameterSets::default();
        let e = sets.slice_start(&[0x26, 0x01, 0xaf]).unwrap_err();
        assert!(e.contains("parameter set 0"), "{e}");
    }

    #[test]
    fn any_bytes_are_read_or_refused_without_a_panic() {
        let mut random = gyrolens_testkit::random::Xorshift::new(0x9e37_79b9_7f4a_7c15u64);
        let mut next = || random.next();
        for n in 0..20_000 {
            let len = (next() % 40) as usize;
            let mut nal: Vec<u8> = (0..len).map(|_| next() as u8).collect();
            if let Some(b) = nal.first_mut() {
                *b = [SPS, PPS, 1, 19, 21][n % 5] << 1;
            }
            let mut sets = ParameterSets::default();
            sets.add(&nal);
            let _ = sets.slice_start(&nal);
            let _ = nal_units(&nal, 1 + n % 4);
        }
    }
}
