//! A byte-level MP4 builder for tests. It writes boxes field by field from
//! ISO/IEC 14496-12, independently of `gyrolens-core`'s writer, and can be told
//! to break them.

/// A box: 32-bit size, type, payload.
pub fn boxed(fourcc: &[u8; 4], payload: &[u8]) -> Vec<u8> {
    let mut out = ((payload.len() + 8) as u32).to_be_bytes().to_vec();
    out.extend_from_slice(fourcc);
    out.extend_from_slice(payload);
    out
}

/// A box with the 64-bit `largesize` header form.
pub fn boxed_large(fourcc: &[u8; 4], payload: &[u8]) -> Vec<u8> {
    let mut out = 1u32.to_be_bytes().to_vec();
    out.extend_from_slice(fourcc);
    out.extend_from_slice(&((payload.len() + 16) as u64).to_be_bytes());
    out.extend_from_slice(payload);
    out
}

/// A full box: version, 24 flag bits, payload.
pub fn full_box(fourcc: &[u8; 4], version: u8, flags: u32, payload: &[u8]) -> Vec<u8> {
    let mut body = vec![version];
    body.extend_from_slice(&flags.to_be_bytes()[1..]);
    body.extend_from_slice(payload);
    boxed(fourcc, &body)
}

fn be32(v: u32) -> [u8; 4] {
    v.to_be_bytes()
}

/// One track to build.
#[derive(Debug, Clone)]
pub struct TrackSpec {
    /// tkhd track id.
    pub track_id: u32,
    /// hdlr handler type.
    pub handler: [u8; 4],
    /// hdlr name.
    pub handler_name: String,
    /// Sample entry fourccs (several stsd entries allowed).
    pub entries: Vec<[u8; 4]>,
    /// Visual sample entry size (for `vide`).
    pub visual: Option<(u16, u16)>,
    /// mdhd timescale.
    pub timescale: u32,
    /// Sample bytes.
    pub samples: Vec<Vec<u8>>,
    /// Sample durations (stts), one per sample.
    pub durations: Vec<u32>,
    /// Composition offsets (ctts), one per sample.
    pub composition_offsets: Option<Vec<i32>>,
    /// Samples per chunk, in order; must add up to the sample count.
    pub chunking: Vec<u32>,
    /// 1-based sample description index of each chunk (default 1).
    pub chunk_entries: Vec<u32>,
    /// Use co64 instead of stco.
    pub co64: bool,
    /// Edit list entries: (segment duration in movie timescale, media time).
    pub edits: Vec<(u32, i32)>,
}

impl TrackSpec {
    /// A `meta`/`gyrf` telemetry track with one chunk.
    pub fn telemetry(track_id: u32, samples: Vec<Vec<u8>>, delta: u32, timescale: u32) -> Self {
        let n = samples.len();
        Self {
            track_id,
            handler: *b"meta",
            handler_name: "GyroflowTelemetry".into(),
            entries: vec![*b"gyrf"],
            visual: None,
            timescale,
            durations: vec![delta; n],
            samples,
            composition_offsets: None,
            chunking: vec![n as u32],
            chunk_entries: Vec::new(),
            co64: false,
            edits: Vec::new(),
        }
    }

    /// An `avc1` video track whose samples are dummy bytes (never decoded as video).
    pub fn video(track_id: u32, frames: usize, delta: u32, timescale: u32) -> Self {
        let samples = (0..frames)
            .map(|i| vec![0xA0 ^ (i as u8); 37 + i % 5])
            .collect();
        Self {
            track_id,
            handler: *b"vide",
            handler_name: "VideoHandler".into(),
            entries: vec![*b"avc1"],
            visual: Some((320, 240)),
            timescale,
            durations: vec![delta; frames],
            samples,
            composition_offsets: None,
            chunking: vec![frames as u32],
            chunk_entries: Vec::new(),
            co64: false,
            edits: Vec::new(),
        }
    }
}

/// Knobs for breaking or varying the file layout.
#[derive(Debug, Clone, Default)]
pub struct Layout {
    /// Put moov before mdat (faststart).
    pub moov_first: bool,
    /// Write mdat with a 64-bit size header.
    pub large_mdat: bool,
    /// Extra boxes appended inside moov after the traks.
    pub moov_extra: Vec<u8>,
    /// Extra boxes inserted inside moov before the traks.
    pub moov_extra_before_traks: Vec<u8>,
}

fn sample_entry(fourcc: &[u8; 4], visual: Option<(u16, u16)>) -> Vec<u8> {
    let mut body = vec![0, 0, 0, 0, 0, 0, 0, 1];
    if let Some((w, h)) = visual {
        // VisualSampleEntry: pre_defined/reserved, size, resolution, frame count, name, depth.
        body.extend_from_slice(&[0; 16]);
        body.extend_from_slice(&w.to_be_bytes());
        body.extend_from_slice(&h.to_be_bytes());
        body.extend_from_slice(&0x0048_0000u32.to_be_bytes());
        body.extend_from_slice(&0x0048_0000u32.to_be_bytes());
        body.extend_from_slice(&[0; 4]);
        body.extend_from_slice(&1u16.to_be_bytes());
        body.extend_from_slice(&[0; 32]);
        body.extend_from_slice(&0x0018u16.to_be_bytes());
        body.extend_from_slice(&(-1i16).to_be_bytes());
        // A minimal avcC (version 1, Main profile, no parameter sets).
        body.extend(boxed(b"avcC", &[1, 77, 0, 40, 0xFF, 0xE0, 0x00]));
    }
    boxed(fourcc, &body)
}

/// The stbl of a track whose chunks start at `chunk_offsets`.
pub fn stbl(t: &TrackSpec, chunk_offsets: &[u64]) -> Vec<u8> {
    let mut stsd = be32(t.entries.len() as u32).to_vec();
    for e in &t.entries {
        stsd.extend(sample_entry(e, t.visual));
    }
    let mut stts = Vec::new();
    let mut runs: Vec<(u32, u32)> = Vec::new();
    for &d in &t.durations {
        match runs.last_mut() {
            Some((n, delta)) if *delta == d => *n += 1,
            _ => runs.push((1, d)),
        }
    }
    stts.extend(be32(runs.len() as u32));
    for (n, d) in runs {
        stts.extend(be32(n));
        stts.extend(be32(d));
    }
    let mut stsc = Vec::new();
    stsc.extend(be32(t.chunking.len() as u32));
    for (i, &n) in t.chunking.iter().enumerate() {
        stsc.extend(be32(i as u32 + 1));
        stsc.extend(be32(n));
        stsc.extend(be32(t.chunk_entries.get(i).copied().unwrap_or(1)));
    }
    let mut stsz = be32(0).to_vec();
    stsz.extend(be32(t.samples.len() as u32));
    for s in &t.samples {
        stsz.extend(be32(s.len() as u32));
    }
    let mut chunks = be32(chunk_offsets.len() as u32).to_vec();
    for &o in chunk_offsets {
        if t.co64 {
            chunks.extend(o.to_be_bytes());
        } else {
            chunks.extend(be32(o as u32));
        }
    }
    let mut out = full_box(b"stsd", 0, 0, &stsd);
    out.extend(full_box(b"stts", 0, 0, &stts));
    if let Some(offsets) = &t.composition_offsets {
        let mut ctts = be32(offsets.len() as u32).to_vec();
        for &o in offsets {
            ctts.extend(be32(1));
            ctts.extend(o.to_be_bytes());
        }
        out.extend(full_box(b"ctts", 1, 0, &ctts));
    }
    out.extend(full_box(b"stsc", 0, 0, &stsc));
    out.extend(full_box(b"stsz", 0, 0, &stsz));
    out.extend(full_box(
        if t.co64 { b"co64" } else { b"stco" },
        0,
        0,
        &chunks,
    ));
    boxed(b"stbl", &out)
}

/// A whole trak around an already built stbl.
pub fn trak(t: &TrackSpec, stbl_box: &[u8]) -> Vec<u8> {
    let media_duration: u32 = t.durations.iter().sum();
    let mut tkhd = vec![0; 8];
    tkhd.extend(be32(t.track_id));
    tkhd.extend([0; 4]);
    tkhd.extend(be32(media_duration));
    tkhd.extend([0; 8 + 2 + 2 + 2 + 2]);
    for m in [0x0001_0000u32, 0, 0, 0, 0x0001_0000, 0, 0, 0, 0x4000_0000] {
        tkhd.extend(be32(m));
    }
    let (w, h) = t.visual.unwrap_or((0, 0));
    tkhd.extend(be32(u32::from(w) << 16));
    tkhd.extend(be32(u32::from(h) << 16));
    let mut mdhd = vec![0; 8];
    mdhd.extend(be32(t.timescale));
    mdhd.extend(be32(media_duration));
    mdhd.extend([0x55, 0xC4, 0, 0]);
    let mut hdlr = vec![0; 4];
    hdlr.extend_from_slice(&t.handler);
    hdlr.extend([0; 12]);
    hdlr.extend_from_slice(t.handler_name.as_bytes());
    hdlr.push(0);
    let media_header = if &t.handler == b"vide" {
        full_box(b"vmhd", 0, 1, &[0; 8])
    } else {
        full_box(b"nmhd", 0, 0, &[])
    };
    let dinf = boxed(
        b"dinf",
        &full_box(
            b"dref",
            0,
            0,
            &[&be32(1)[..], &full_box(b"url ", 0, 1, &[])].concat(),
        ),
    );
    let minf = boxed(b"minf", &[media_header, dinf, stbl_box.to_vec()].concat());
    let mdia = boxed(
        b"mdia",
        &[
            full_box(b"mdhd", 0, 0, &mdhd),
            full_box(b"hdlr", 0, 0, &hdlr),
            minf,
        ]
        .concat(),
    );
    let mut body = full_box(b"tkhd", 0, 3, &tkhd);
    if !t.edits.is_empty() {
        let mut elst = be32(t.edits.len() as u32).to_vec();
        for &(duration, media_time) in &t.edits {
            elst.extend(be32(duration));
            elst.extend(media_time.to_be_bytes());
            elst.extend([0, 1, 0, 0]);
        }
        body.extend(boxed(b"edts", &full_box(b"elst", 0, 0, &elst)));
    }
    body.extend(mdia);
    boxed(b"trak", &body)
}

/// An mvhd with movie timescale 1000.
pub fn mvhd(duration: u32, next_track_id: u32) -> Vec<u8> {
    let mut p = vec![0; 8];
    p.extend(be32(1000));
    p.extend(be32(duration));
    p.extend([0, 1, 0, 0, 1, 0]);
    p.extend([0; 10]);
    for m in [0x0001_0000u32, 0, 0, 0, 0x0001_0000, 0, 0, 0, 0x4000_0000] {
        p.extend(be32(m));
    }
    p.extend([0; 24]);
    p.extend(be32(next_track_id));
    full_box(b"mvhd", 0, 0, &p)
}

/// The ftyp every built file starts with.
pub fn ftyp() -> Vec<u8> {
    boxed(b"ftyp", b"isom\0\0\x02\0isomiso2mp41")
}

/// A complete MP4 with the given tracks; sample data of all tracks in one mdat.
pub fn movie(tracks: &[TrackSpec], layout: &Layout) -> Vec<u8> {
    let ftyp = ftyp();
    let payload: Vec<u8> = tracks.iter().flat_map(|t| t.samples.concat()).collect();
    let mdat = if layout.large_mdat {
        boxed_large(b"mdat", &payload)
    } else {
        boxed(b"mdat", &payload)
    };
    let mdat_header = mdat.len() - payload.len();
    let build_moov = |data_start: u64| {
        let mut traks = Vec::new();
        let mut pos = data_start;
        for t in tracks {
            let mut offsets = Vec::new();
            let mut sample = 0usize;
            for &n in &t.chunking {
                offsets.push(pos);
                for s in &t.samples[sample..sample + n as usize] {
                    pos += s.len() as u64;
                }
                sample += n as usize;
            }
            traks.extend(trak(t, &stbl(t, &offsets)));
        }
        let duration = tracks
            .iter()
            .map(|t| t.durations.iter().sum::<u32>() * 1000 / t.timescale.max(1))
            .max()
            .unwrap_or(0);
        let next = tracks.iter().map(|t| t.track_id).max().unwrap_or(0) + 1;
        boxed(
            b"moov",
            &[
                mvhd(duration, next),
                layout.moov_extra_before_traks.clone(),
                traks,
                layout.moov_extra.clone(),
            ]
            .concat(),
        )
    };
    if layout.moov_first {
        let size = build_moov(0).len();
        let moov = build_moov((ftyp.len() + size + mdat_header) as u64);
        [ftyp, moov, mdat].concat()
    } else {
        let moov = build_moov((ftyp.len() + mdat_header) as u64);
        [ftyp, mdat, moov].concat()
    }
}

/// A fragmented MP4: a moov with an empty sample table and mvex/trex, then one
/// moof + mdat per fragment, each holding `fragments[i]` samples of duration `delta`.
pub fn fragmented(track: &TrackSpec, fragments: &[Vec<Vec<u8>>], delta: u32) -> Vec<u8> {
    let empty = TrackSpec {
        samples: Vec::new(),
        durations: Vec::new(),
        chunking: Vec::new(),
        ..track.clone()
    };
    let mut trex = be32(track.track_id).to_vec();
    trex.extend(be32(1));
    trex.extend(be32(delta));
    trex.extend(be32(0));
    trex.extend(be32(0));
    let mvex = boxed(b"mvex", &full_box(b"trex", 0, 0, &trex));
    let moov = boxed(
        b"moov",
        &[
            mvhd(0, track.track_id + 1),
            trak(&empty, &stbl(&empty, &[])),
            mvex,
        ]
        .concat(),
    );
    let mut out = [ftyp(), moov].concat();
    let mut decode_time = 0u64;
    for (i, samples) in fragments.iter().enumerate() {
        let build = |data_offset: i32| {
            let mfhd = full_box(b"mfhd", 0, 0, &be32(i as u32 + 1));
            // default-base-is-moof
            let tfhd = full_box(b"tfhd", 0, 0x02_0000, &be32(track.track_id));
            let tfdt = full_box(b"tfdt", 1, 0, &decode_time.to_be_bytes());
            let mut trun = be32(samples.len() as u32).to_vec();
            trun.extend(data_offset.to_be_bytes());
            for s in samples {
                trun.extend(be32(delta));
                trun.extend(be32(s.len() as u32));
            }
            let trun = full_box(b"trun", 0, 0x000001 | 0x000100 | 0x000200, &trun);
            boxed(
                b"moof",
                &[mfhd, boxed(b"traf", &[tfhd, tfdt, trun].concat())].concat(),
            )
        };
        let moof_len = build(0).len();
        let moof = build((moof_len + 8) as i32);
        out.extend(moof);
        out.extend(boxed(b"mdat", &samples.concat()));
        decode_time += u64::from(delta) * samples.len() as u64;
    }
    out
}
