//! The box tree with the key fields of each box, like `mp4dump`: offsets,
//! sizes, version/flags and decoded fields; a malformed box carries its error
//! and a short hex dump.

use serde::ser::SerializeMap;
use serde::{Serialize, Serializer};
use shiguredo_mp4::Decode;
use shiguredo_mp4::boxes::{
    Co64Box, CttsBox, ElstBox, FtypBox, HdlrBox, MdhdBox, MfhdBox, MvhdBox, SampleEntry, StcoBox,
    StscBox, StssBox, StszBox, SttsBox, TfdtBox, TfhdBox, TkhdBox, TrexBox, TrunBox,
};

use super::tree::{BoxNode, BoxTree, FourCc};
use crate::source::ByteSource;

/// Boxes whose payload starts with a version byte and 24 flag bits.
const FULL_BOXES: &[&[u8; 4]] = &[
    b"mvhd", b"tkhd", b"mdhd", b"hdlr", b"elst", b"stsd", b"stts", b"ctts", b"stsc", b"stsz",
    b"stco", b"co64", b"stss", b"vmhd", b"smhd", b"nmhd", b"dref", b"url ", b"mehd", b"trex",
    b"mfhd", b"tfhd", b"tfdt", b"trun", b"sdtp", b"cslg", b"sidx",
];

/// Bytes of a malformed box shown in its hex dump.
const HEX_BYTES: u64 = 32;

/// Ordered name → value pairs.
#[derive(Debug, Clone, Default)]
pub struct Fields(pub Vec<(String, String)>);

impl Serialize for Fields {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

impl Fields {
    fn add(&mut self, name: &str, value: impl ToString) {
        self.0.push((name.to_owned(), value.to_string()));
    }
}

/// One box of the dump.
#[derive(Debug, Clone, Serialize)]
pub struct DumpNode {
    /// Box type.
    #[serde(rename = "type")]
    pub fourcc: FourCc,
    /// Byte offset of the header.
    pub offset: u64,
    /// Header size in bytes.
    pub header_size: u64,
    /// Declared size in bytes.
    pub size: u64,
    /// Version, for full boxes.
    pub version: Option<u8>,
    /// Flags, for full boxes.
    pub flags: Option<u32>,
    /// Key fields, decoded.
    pub fields: Fields,
    /// What is wrong with the box.
    pub error: Option<String>,
    /// The first bytes of a malformed box, as hex.
    pub hex: Option<String>,
    /// Children.
    pub children: Vec<DumpNode>,
}

/// Builds the dump of a whole file.
pub fn dump(source: &dyn ByteSource, tree: &BoxTree) -> Vec<DumpNode> {
    tree.boxes.iter().map(|b| dump_node(source, b)).collect()
}

fn dump_node(source: &dyn ByteSource, node: &BoxNode) -> DumpNode {
    let mut out = DumpNode {
        fourcc: node.fourcc,
        offset: node.offset,
        header_size: node.header_size,
        size: node.size,
        version: None,
        flags: None,
        fields: Fields::default(),
        error: node.error.clone(),
        hex: None,
        children: node.children.iter().map(|c| dump_node(source, c)).collect(),
    };
    if node.error.is_none() {
        if FULL_BOXES.contains(&&node.fourcc.0) {
            let mut vf = [0u8; 4];
            if source.read_exact_at(node.payload_offset(), &mut vf).is_ok() {
                out.version = Some(vf[0]);
                out.flags = Some(u32::from_be_bytes([0, vf[1], vf[2], vf[3]]));
            }
        }
        if let Err(e) = key_fields(source, node, &mut out.fields) {
            out.error = Some(e);
        }
    }
    if out.error.is_some() {
        let len = node
            .size
            .min(HEX_BYTES)
            .min(source.len().saturating_sub(node.offset));
        if let Ok(bytes) = source.read_range(node.offset, len) {
            out.hex = Some(
                bytes
                    .iter()
                    .map(|b| format!("{b:02x}"))
                    .collect::<Vec<_>>()
                    .join(" "),
            );
        }
    }
    out
}

/// Largest box decoded for its fields (sample tables of long clips included).
const MAX_FIELD_BOX: u64 = 64 << 20;

fn key_fields(source: &dyn ByteSource, node: &BoxNode, f: &mut Fields) -> Result<(), String> {
    let decodable = matches!(
        &node.fourcc.0,
        b"ftyp"
            | b"mvhd"
            | b"tkhd"
            | b"mdhd"
            | b"hdlr"
            | b"elst"
            | b"stts"
            | b"ctts"
            | b"stsc"
            | b"stsz"
            | b"stco"
            | b"co64"
            | b"stss"
            | b"trex"
            | b"mfhd"
            | b"tfhd"
            | b"tfdt"
            | b"trun"
    ) || node.fourcc.0 == *b"stsd";
    let is_entry = node.header_size > 0 && is_sample_entry(&node.fourcc);
    if !(decodable || is_entry) || node.size > MAX_FIELD_BOX {
        return Ok(());
    }
    let bytes = source
        .read_range(node.offset, node.size)
        .map_err(|e| e.to_string())?;
    let reason = |e: shiguredo_mp4::Error| super::movie::crate_error(&e);
    match &node.fourcc.0 {
        b"ftyp" => {
            let (b, _) = FtypBox::decode(&bytes).map_err(reason)?;
            f.add("major_brand", FourCc(b.major_brand.get()));
            f.add("minor_version", b.minor_version);
            let brands: Vec<String> = b
                .compatible_brands
                .iter()
                .map(|b| FourCc(b.get()).to_string())
                .collect();
            f.add("compatible_brands", brands.join(","));
        }
        b"mvhd" => {
            let (b, _) = MvhdBox::decode(&bytes).map_err(reason)?;
            f.add("timescale", b.timescale);
            f.add("duration", b.duration);
            f.add("next_track_id", b.next_track_id);
        }
        b"tkhd" => {
            let (b, _) = TkhdBox::decode(&bytes).map_err(reason)?;
            f.add("track_id", b.track_id);
            f.add("duration", b.duration);
            f.add("width", b.width.integer);
            f.add("height", b.height.integer);
            f.add("enabled", b.flag_track_enabled);
        }
        b"mdhd" => {
            let (b, _) = MdhdBox::decode(&bytes).map_err(reason)?;
            f.add("timescale", b.timescale);
            f.add("duration", b.duration);
            f.add("language", b.language);
        }
        b"hdlr" => {
            let (b, _) = HdlrBox::decode(&bytes).map_err(reason)?;
            f.add("handler_type", FourCc(b.handler_type));
            let name = b.name.split(|c| *c == 0).next().unwrap_or_default();
            f.add("name", String::from_utf8_lossy(name));
        }
        b"elst" => {
            let (b, _) = ElstBox::decode(&bytes).map_err(reason)?;
            f.add("entries", b.entries.len());
            for (i, e) in b.entries.iter().take(4).enumerate() {
                f.add(
                    &format!("entry[{i}]"),
                    format!(
                        "duration={} media_time={} rate={}",
                        e.edit_duration, e.media_time, e.media_rate.integer
                    ),
                );
            }
        }
        b"stsd" => {
            let count = bytes
                .get(12..16)
                .map(|c| u32::from_be_bytes([c[0], c[1], c[2], c[3]]));
            f.add("entry_count", count.map_or("?".into(), |c| c.to_string()));
        }
        b"stts" => {
            let (b, _) = SttsBox::decode(&bytes).map_err(reason)?;
            let samples: u64 = b.entries.iter().map(|e| u64::from(e.sample_count)).sum();
            f.add("entries", b.entries.len());
            f.add("samples", samples);
            if let Some(e) = b.entries.first() {
                f.add("first_delta", e.sample_delta);
            }
        }
        b"ctts" => {
            let (b, _) = CttsBox::decode(&bytes).map_err(reason)?;
            f.add("entries", b.entries.len());
        }
        b"stsc" => {
            let (b, _) = StscBox::decode(&bytes).map_err(reason)?;
            f.add("entries", b.entries.len());
            if let Some(e) = b.entries.first() {
                f.add("first_samples_per_chunk", e.sample_per_chunk);
            }
        }
        b"stsz" => match StszBox::decode(&bytes).map_err(reason)? {
            (
                StszBox::Fixed {
                    sample_size,
                    sample_count,
                },
                _,
            ) => {
                f.add("sample_size", sample_size);
                f.add("sample_count", sample_count);
            }
            (StszBox::Variable { entry_sizes }, _) => {
                f.add("sample_size", 0);
                f.add("sample_count", entry_sizes.len());
                if let Some(max) = entry_sizes.iter().max() {
                    f.add("largest", max);
                }
            }
        },
        b"stco" => {
            let (b, _) = StcoBox::decode(&bytes).map_err(reason)?;
            f.add("chunks", b.chunk_offsets.len());
            if let Some(o) = b.chunk_offsets.first() {
                f.add("first_offset", o);
            }
        }
        b"co64" => {
            let (b, _) = Co64Box::decode(&bytes).map_err(reason)?;
            f.add("chunks", b.chunk_offsets.len());
            if let Some(o) = b.chunk_offsets.first() {
                f.add("first_offset", o);
            }
        }
        b"stss" => {
            let (b, _) = StssBox::decode(&bytes).map_err(reason)?;
            f.add("sync_samples", b.sample_numbers.len());
        }
        b"trex" => {
            let (b, _) = TrexBox::decode(&bytes).map_err(reason)?;
            f.add("track_id", b.track_id);
            f.add("default_sample_duration", b.default_sample_duration);
            f.add("default_sample_size", b.default_sample_size);
        }
        b"mfhd" => {
            let (b, _) = MfhdBox::decode(&bytes).map_err(reason)?;
            f.add("sequence_number", b.sequence_number);
        }
        b"tfhd" => {
            let (b, _) = TfhdBox::decode(&bytes).map_err(reason)?;
            f.add("track_id", b.track_id);
            if let Some(o) = b.base_data_offset {
                f.add("base_data_offset", o);
            }
            f.add("default_base_is_moof", b.default_base_is_moof);
        }
        b"tfdt" => {
            let (b, _) = TfdtBox::decode(&bytes).map_err(reason)?;
            f.add("base_media_decode_time", b.base_media_decode_time);
        }
        b"trun" => {
            let (b, _) = TrunBox::decode(&bytes).map_err(reason)?;
            f.add("samples", b.samples.len());
            if let Some(o) = b.data_offset {
                f.add("data_offset", o);
            }
        }
        _ => {
            let (entry, _) = SampleEntry::decode(&bytes).map_err(reason)?;
            if let Some((w, h)) = entry.video_resolution() {
                f.add("width", w);
                f.add("height", h);
            }
        }
    }
    Ok(())
}

/// Sample entries that show up as children of `stsd` and are worth decoding.
fn is_sample_entry(fourcc: &FourCc) -> bool {
    matches!(
        &fourcc.0,
        b"avc1" | b"avc3" | b"hev1" | b"hvc1" | b"vp08" | b"vp09" | b"av01" | b"mp4a" | b"Opus"
    )
}

/// Renders the dump as indented text, one box per line.
pub fn render_text(nodes: &[DumpNode]) -> String {
    fn visit(nodes: &[DumpNode], depth: usize, out: &mut String) {
        for n in nodes {
            let indent = "  ".repeat(depth);
            let mut line = format!(
                "{indent}[{}] @{} size={} header={}",
                n.fourcc, n.offset, n.size, n.header_size
            );
            if let (Some(v), Some(fl)) = (n.version, n.flags) {
                line.push_str(&format!(" v{v} flags=0x{fl:06x}"));
            }
            for (k, v) in &n.fields.0 {
                line.push_str(&format!(" {k}={v}"));
            }
            out.push_str(&line);
            out.push('\n');
            if let Some(e) = &n.error {
                out.push_str(&format!("{indent}  !! error: {e}\n"));
            }
            if let Some(h) = &n.hex {
                out.push_str(&format!("{indent}  !! bytes: {h}\n"));
            }
            visit(&n.children, depth + 1, out);
        }
    }
    let mut out = String::new();
    visit(nodes, 0, &mut out);
    out
}
