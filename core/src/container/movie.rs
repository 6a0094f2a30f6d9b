//! Reads the movie structure (`moov`, its tracks, and any `moof` fragments)
//! out of a box tree, recording every problem with its box path and offset and
//! carrying on with whatever is still readable.

use std::collections::HashMap;

use serde::Serialize;
use shiguredo_mp4::aux::SampleTableAccessor;
use shiguredo_mp4::boxes::{MoofBox, MvexBox, MvhdBox, SampleEntry, StszBox, TrakBox, TrexBox};
use shiguredo_mp4::{Decode, Either, Encode};

use super::track::{Edit, SampleEntryInfo, SampleRef, Track};
use super::tree::{BoxNode, BoxTree, FourCc};
use crate::source::ByteSource;

/// A problem found in the container, located by box path and byte offset.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContainerProblem {
    /// Box path, e.g. `moov/trak[2]/mdia/minf/stbl`.
    pub path: String,
    /// Byte offset of the box (or sample) in the file.
    pub offset: u64,
    /// What is wrong.
    pub message: String,
}

/// The movie as the container describes it.
#[derive(Debug, Clone, Serialize)]
pub struct Movie {
    /// File length in bytes.
    pub file_size: u64,
    /// `mvhd` timescale (ticks per second), 1000 when `mvhd` is unreadable.
    pub movie_timescale: u32,
    /// `mvhd` duration in the movie timescale.
    pub movie_duration: u64,
    /// `mvhd` next track id.
    pub next_track_id: u32,
    /// Byte offset of `moov`.
    pub moov_offset: Option<u64>,
    /// Byte offsets of the `mdat` boxes.
    pub mdat_offsets: Vec<u64>,
    /// Whether the file has movie fragments (`moof`).
    pub fragmented: bool,
    /// Number of `moof` boxes.
    pub fragment_count: usize,
    /// The tracks, in `moov` order.
    pub tracks: Vec<Track>,
    /// Everything that could not be read, with where it was.
    pub problems: Vec<ContainerProblem>,
}

/// Largest box the reader loads into memory to decode (a `moov` of a long clip
/// is a few MB; this bounds what a hostile size field can make us read).
const MAX_DECODED_BOX: u64 = 1 << 30;

impl Movie {
    /// Reads the movie out of the tree of `source`.
    pub fn read(source: &dyn ByteSource, tree: &BoxTree) -> Self {
        let mut movie = Movie {
            file_size: tree.file_size,
            movie_timescale: 1000,
            movie_duration: 0,
            next_track_id: 1,
            moov_offset: None,
            mdat_offsets: Vec::new(),
            fragmented: false,
            fragment_count: 0,
            tracks: Vec::new(),
            problems: Vec::new(),
        };
        for (path, offset, message) in tree.errors() {
            movie.problem(path, offset, message);
        }
        movie.mdat_offsets = tree
            .boxes
            .iter()
            .filter(|b| &b.fourcc.0 == b"mdat")
            .map(|b| b.offset)
            .collect();
        let moovs: Vec<&BoxNode> = tree
            .boxes
            .iter()
            .filter(|b| &b.fourcc.0 == b"moov")
            .collect();
        if moovs.len() > 1 {
            movie.problem(
                "moov".into(),
                moovs[1].offset,
                format!("{} moov boxes; only the first is read", moovs.len()),
            );
        }
        let Some(moov) = moovs.first() else {
            movie.problem(
                "(file)".into(),
                0,
                "no moov box: not an MP4/MOV movie".into(),
            );
            return movie;
        };
        movie.moov_offset = Some(moov.offset);
        movie.read_moov(source, moov);
        let trex = movie.read_trex(source, moov);
        let moofs: Vec<&BoxNode> = tree
            .boxes
            .iter()
            .filter(|b| &b.fourcc.0 == b"moof")
            .collect();
        movie.fragment_count = moofs.len();
        movie.fragmented = !moofs.is_empty() || moov.child(b"mvex").is_some();
        let mut next_decode_time: HashMap<u32, u64> = movie
            .tracks
            .iter()
            .map(|t| {
                let end = t
                    .samples
                    .last()
                    .map_or(0, |s| s.decode_time + u64::from(s.duration));
                (t.track_id, end)
            })
            .collect();
        for (index, moof) in moofs.iter().enumerate() {
            movie.read_moof(source, moof, index as u32, &trex, &mut next_decode_time);
        }
        movie
    }

    fn problem(&mut self, path: String, offset: u64, message: String) {
        self.problems.push(ContainerProblem {
            path,
            offset,
            message,
        });
    }

    /// Loads a box's bytes for decoding, or records why it cannot.
    fn box_bytes(
        &mut self,
        source: &dyn ByteSource,
        node: &BoxNode,
        path: &str,
    ) -> Option<Vec<u8>> {
        if node.size > MAX_DECODED_BOX {
            self.problem(
                path.into(),
                node.offset,
                format!("box of {} bytes is too large to decode", node.size),
            );
            return None;
        }
        match source.read_range(node.offset, node.size) {
            Ok(bytes) => Some(bytes),
            Err(e) => {
                self.problem(
                    path.into(),
                    node.offset,
                    format!("cannot read the box: {e}"),
                );
                None
            }
        }
    }

    fn read_moov(&mut self, source: &dyn ByteSource, moov: &BoxNode) {
        match moov.child(b"mvhd") {
            Some(node) => {
                if let Some(bytes) = self.box_bytes(source, node, "moov/mvhd") {
                    match MvhdBox::decode(&bytes) {
                        Ok((mvhd, _)) => {
                            self.movie_timescale = mvhd.timescale.get();
                            self.movie_duration = mvhd.duration;
                            self.next_track_id = mvhd.next_track_id;
                        }
                        Err(e) => self.problem("moov/mvhd".into(), node.offset, crate_error(&e)),
                    }
                }
            }
            None => self.problem("moov".into(), moov.offset, "moov has no mvhd".into()),
        }
        for (i, node) in moov.children_of(b"trak").enumerate() {
            let path = format!("moov/trak[{}]", i + 1);
            if let Some(bytes) = self.box_bytes(source, node, &path) {
                match TrakBox::decode(&bytes) {
                    Ok((trak, _)) => {
                        let track = self.track_from(&trak, path, node.offset, source.len());
                        self.tracks.push(track);
                    }
                    Err(e) => {
                        let inner = e.box_type.map(|t| format!(" ({t})")).unwrap_or_default();
                        self.problem(
                            path,
                            node.offset,
                            format!("cannot decode the track{inner}: {}", crate_error(&e)),
                        );
                    }
                }
            }
        }
    }

    fn read_trex(&mut self, source: &dyn ByteSource, moov: &BoxNode) -> HashMap<u32, TrexBox> {
        let Some(node) = moov.child(b"mvex") else {
            return HashMap::new();
        };
        let Some(bytes) = self.box_bytes(source, node, "moov/mvex") else {
            return HashMap::new();
        };
        match MvexBox::decode(&bytes) {
            Ok((mvex, _)) => mvex
                .trex_boxes
                .into_iter()
                .map(|t| (t.track_id, t))
                .collect(),
            Err(e) => {
                self.problem("moov/mvex".into(), node.offset, crate_error(&e));
                HashMap::new()
            }
        }
    }

    fn track_from(&mut self, trak: &TrakBox, path: String, offset: u64, file_size: u64) -> Track {
        let mdia = &trak.mdia_box;
        let stbl = &mdia.minf_box.stbl_box;
        let sample_entries = stbl
            .stsd_box
            .entries
            .iter()
            .map(|entry| {
                let fourcc = entry_fourcc(entry);
                let resolution = entry.video_resolution();
                SampleEntryInfo {
                    fourcc,
                    width: resolution.map(|r| r.0),
                    height: resolution.map(|r| r.1),
                }
            })
            .collect();
        let edits = trak
            .edts_box
            .as_ref()
            .and_then(|e| e.elst_box.as_ref())
            .map(|elst| {
                elst.entries
                    .iter()
                    .map(|e| Edit {
                        segment_duration: e.edit_duration,
                        media_time: e.media_time,
                        media_rate: f64::from(e.media_rate.integer)
                            + f64::from(e.media_rate.fraction) / 65536.0,
                    })
                    .collect()
            })
            .unwrap_or_default();
        let name = mdia
            .hdlr_box
            .name
            .split(|b| *b == 0)
            .next()
            .unwrap_or_default();
        let (chunk_count, uses_co64) = match &stbl.stco_or_co64_box {
            Either::A(stco) => (stco.chunk_offsets.len() as u32, false),
            Either::B(co64) => (co64.chunk_offsets.len() as u32, true),
        };
        let mut track = Track {
            track_id: trak.tkhd_box.track_id,
            box_path: path,
            offset,
            handler_type: FourCc(mdia.hdlr_box.handler_type),
            handler_name: String::from_utf8_lossy(name).into_owned(),
            timescale: mdia.mdhd_box.timescale.get(),
            media_duration: mdia.mdhd_box.duration,
            display_size: (
                trak.tkhd_box.width.integer.max(0) as u16,
                trak.tkhd_box.height.integer.max(0) as u16,
            ),
            sample_entries,
            edits,
            samples: Vec::new(),
            chunk_count,
            uses_co64,
            avc_config: stbl.stsd_box.entries.iter().find_map(|e| match e {
                SampleEntry::Avc1(b) => b.avcc_box.encode_to_vec().ok().map(|v| v[8..].to_vec()),
                _ => None,
            }),
            coded_entry: stbl
                .stsd_box
                .entries
                .iter()
                .find(|e| {
                    matches!(
                        e,
                        SampleEntry::Avc1(_)
                            | SampleEntry::Hvc1(_)
                            | SampleEntry::Hev1(_)
                            | SampleEntry::Mp4a(_)
                    )
                })
                .cloned(),
        };
        track.samples = self.sample_table(stbl, &track.box_path, offset, file_size);
        track
    }

    /// Flattens `stbl` into one `SampleRef` per sample.
    fn sample_table(
        &mut self,
        stbl: &shiguredo_mp4::boxes::StblBox,
        track_path: &str,
        offset: u64,
        file_size: u64,
    ) -> Vec<SampleRef> {
        let path = format!("{track_path}/mdia/minf/stbl");
        // A fixed sample size times a huge count can describe far more samples than
        // the file holds; list only those that could fit.
        let mut limit = usize::MAX;
        if let StszBox::Fixed {
            sample_size,
            sample_count,
        } = &stbl.stsz_box
        {
            let fit = file_size / u64::from(sample_size.get());
            if u64::from(*sample_count) > fit {
                self.problem(
                    format!("{path}/stsz"),
                    offset,
                    format!(
                        "stsz declares {sample_count} samples of {} bytes, but the file ({file_size} bytes) holds at most {fit}",
                        sample_size.get()
                    ),
                );
                limit = fit as usize;
            }
        }
        let table = match SampleTableAccessor::new(stbl) {
            Ok(table) => table,
            Err(e) => {
                self.problem(path, offset, format!("inconsistent sample table: {e}"));
                return Vec::new();
            }
        };
        table
            .samples()
            .take(limit)
            .map(|s| SampleRef {
                offset: s.data_offset(),
                size: s.data_size(),
                decode_time: s.timestamp(),
                duration: s.duration(),
                composition_offset: s.composition_time_offset().unwrap_or(0),
                entry_index: s.chunk().sample_entry_index() as u32,
                fragment: None,
                sync: s.is_sync_sample(),
            })
            .collect()
    }

    fn read_moof(
        &mut self,
        source: &dyn ByteSource,
        node: &BoxNode,
        index: u32,
        trex: &HashMap<u32, TrexBox>,
        next_decode_time: &mut HashMap<u32, u64>,
    ) {
        let path = format!("moof[{}]", index + 1);
        let Some(bytes) = self.box_bytes(source, node, &path) else {
            return;
        };
        let moof = match MoofBox::decode(&bytes) {
            Ok((moof, _)) => moof,
            Err(e) => {
                self.problem(
                    path,
                    node.offset,
                    format!("cannot decode the fragment: {}", crate_error(&e)),
                );
                return;
            }
        };
        // Per ISO/IEC 14496-12 8.8.7: without an explicit base, the first traf's
        // data starts at the moof, and each later traf's where the previous one's ended.
        let mut previous_data_end = node.offset;
        for (t, traf) in moof.traf_boxes.iter().enumerate() {
            let traf_path = format!("{path}/traf[{}]", t + 1);
            let tfhd = &traf.tfhd_box;
            let Some(track_index) = self
                .tracks
                .iter()
                .position(|tr| tr.track_id == tfhd.track_id)
            else {
                self.problem(
                    traf_path,
                    node.offset,
                    format!(
                        "fragment for track {} that moov does not declare",
                        tfhd.track_id
                    ),
                );
                continue;
            };
            let defaults = trex.get(&tfhd.track_id);
            let default_size = tfhd
                .default_sample_size
                .or(defaults.map(|d| d.default_sample_size))
                .unwrap_or(0);
            let default_duration = tfhd
                .default_sample_duration
                .or(defaults.map(|d| d.default_sample_duration))
                .unwrap_or(0);
            let entry_index = tfhd
                .sample_description_index
                .or(defaults.map(|d| d.default_sample_description_index))
                .unwrap_or(1)
                .saturating_sub(1);
            let base = match tfhd.base_data_offset {
                Some(base) => base,
                None if tfhd.default_base_is_moof || t == 0 => node.offset,
                None => previous_data_end,
            };
            let mut decode_time = traf
                .tfdt_box
                .as_ref()
                .map(|d| d.base_media_decode_time)
                .unwrap_or_else(|| next_decode_time.get(&tfhd.track_id).copied().unwrap_or(0));
            let mut data_pos = base;
            let mut new_samples = Vec::new();
            for trun in &traf.trun_boxes {
                if let Some(rel) = trun.data_offset {
                    match base.checked_add_signed(i64::from(rel)) {
                        Some(pos) => data_pos = pos,
                        None => {
                            self.problem(
                                traf_path.clone(),
                                node.offset,
                                format!(
                                    "trun data offset {rel} points before the start of the file"
                                ),
                            );
                            continue;
                        }
                    }
                }
                for (k, sample) in trun.samples.iter().enumerate() {
                    let flags = sample
                        .flags
                        .or(if k == 0 {
                            trun.first_sample_flags
                        } else {
                            None
                        })
                        .or(tfhd.default_sample_flags)
                        .or(defaults.map(|d| d.default_sample_flags));
                    let size = sample.size.unwrap_or(default_size);
                    let duration = sample.duration.unwrap_or(default_duration);
                    new_samples.push(SampleRef {
                        offset: data_pos,
                        size,
                        decode_time,
                        duration,
                        composition_offset: sample.composition_time_offset.unwrap_or(0),
                        entry_index,
                        fragment: Some(index),
                        sync: flags.is_none_or(|f| !f.sample_is_non_sync_sample()),
                    });
                    data_pos = data_pos.saturating_add(u64::from(size));
                    decode_time = decode_time.saturating_add(u64::from(duration));
                }
            }
            previous_data_end = data_pos;
            next_decode_time.insert(tfhd.track_id, decode_time);
            self.tracks[track_index].samples.extend(new_samples);
        }
    }
}

/// The MP4 crate's error in words: its reason, or its kind when it gives none.
pub fn crate_error(e: &shiguredo_mp4::Error) -> String {
    use shiguredo_mp4::ErrorKind;
    if !e.reason.is_empty() {
        return e.reason.clone();
    }
    match e.kind {
        ErrorKind::InsufficientBuffer => "the box ends before its fields do".into(),
        ErrorKind::InvalidData => "invalid data".into(),
        ErrorKind::InvalidInput => "invalid input".into(),
        ErrorKind::Unsupported => "unsupported".into(),
    }
}

/// The fourcc of a decoded sample entry.
fn entry_fourcc(entry: &SampleEntry) -> FourCc {
    use shiguredo_mp4::BaseBox;
    let mut code = [b'?'; 4];
    let bytes = entry.box_type().as_bytes().to_vec();
    if bytes.len() == 4 {
        code.copy_from_slice(&bytes);
    }
    FourCc(code)
}
