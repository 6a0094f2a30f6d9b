//! A tolerant walk of the ISO-BMFF box tree.
//!
//! Every child is confined to its parent's bytes. A malformed box (size smaller
//! than its header, larger than its parent, size 0 below the top level) is kept
//! in the tree with an error, and its siblings after it are not trusted: the
//! walk of that level stops there, as a reader cannot know where the next box
//! would begin.

use std::fmt;

use crate::source::ByteSource;

/// Deepest nesting the walk descends to; real files stay far below this.
const MAX_DEPTH: usize = 16;

/// A four-character box or sample-entry code.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FourCc(pub [u8; 4]);

impl fmt::Display for FourCc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for &b in &self.0 {
            if b.is_ascii_graphic() || b == b' ' {
                write!(f, "{}", b as char)?;
            } else {
                write!(f, "\\x{b:02x}")?;
            }
        }
        Ok(())
    }
}

impl fmt::Debug for FourCc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "'{self}'")
    }
}

impl serde::Serialize for FourCc {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&self.to_string())
    }
}

/// One box of the tree, as found in the file.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BoxNode {
    /// The box type.
    pub fourcc: FourCc,
    /// Byte offset of the box header in the file.
    pub offset: u64,
    /// Header length in bytes (8, 16 with a 64-bit size, +16 for `uuid`).
    pub header_size: u64,
    /// Declared size in bytes, header included (for size 0: up to the end of the file).
    pub size: u64,
    /// Whether the header used the 64-bit `largesize` form.
    pub large_size: bool,
    /// Boxes inside this one, for container boxes.
    pub children: Vec<BoxNode>,
    /// What is wrong with this box, if anything.
    pub error: Option<String>,
}

impl BoxNode {
    /// Offset of the first payload byte.
    pub fn payload_offset(&self) -> u64 {
        self.offset + self.header_size
    }

    /// Bytes of this box that actually lie inside its parent (less than `size` when truncated).
    pub fn available_size(&self, parent_end: u64) -> u64 {
        self.size.min(parent_end.saturating_sub(self.offset))
    }

    /// The first direct child of the given type.
    pub fn child(&self, fourcc: &[u8; 4]) -> Option<&BoxNode> {
        self.children.iter().find(|c| &c.fourcc.0 == fourcc)
    }

    /// All direct children of the given type.
    pub fn children_of<'a>(&'a self, fourcc: &'a [u8; 4]) -> impl Iterator<Item = &'a BoxNode> {
        self.children.iter().filter(move |c| &c.fourcc.0 == fourcc)
    }
}

/// The whole tree of a file: its top-level boxes.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BoxTree {
    /// File length in bytes.
    pub file_size: u64,
    /// The top-level boxes in file order.
    pub boxes: Vec<BoxNode>,
}

impl BoxTree {
    /// Walks the whole file.
    pub fn read(source: &dyn ByteSource) -> Self {
        let file_size = source.len();
        Self {
            file_size,
            boxes: walk(source, 0, file_size, 0),
        }
    }

    /// The first top-level box of the given type.
    pub fn top(&self, fourcc: &[u8; 4]) -> Option<&BoxNode> {
        self.boxes.iter().find(|b| &b.fourcc.0 == fourcc)
    }

    /// Every error in the tree, with the box path and offset of the box it belongs to.
    pub fn errors(&self) -> Vec<(String, u64, String)> {
        fn visit(nodes: &[BoxNode], prefix: &str, out: &mut Vec<(String, u64, String)>) {
            for (node, name) in nodes.iter().zip(path_segments(nodes)) {
                let path = if prefix.is_empty() {
                    name
                } else {
                    format!("{prefix}/{name}")
                };
                if let Some(error) = &node.error {
                    out.push((path.clone(), node.offset, error.clone()));
                }
                if !node.children.is_empty() {
                    visit(&node.children, &path, out);
                }
            }
        }
        let mut out = Vec::new();
        visit(&self.boxes, "", &mut out);
        out
    }
}

/// Boxes that repeat among their siblings; their paths carry a 1-based index.
const REPEATING: &[&[u8; 4]] = &[b"trak", b"moof", b"traf", b"trun", b"mdat"];

/// The path segment of each of `nodes`: its type, with `[n]` for repeating
/// boxes (`trak[2]` is the second `trak` among its siblings). One pass, so a
/// level of many thousand boxes stays linear.
pub fn path_segments(nodes: &[BoxNode]) -> Vec<String> {
    let mut seen: std::collections::HashMap<FourCc, usize> = std::collections::HashMap::new();
    nodes
        .iter()
        .map(|node| {
            let fourcc = node.fourcc;
            if REPEATING.contains(&&fourcc.0) {
                let n = seen.entry(fourcc).or_insert(0);
                *n += 1;
                format!("{fourcc}[{n}]")
            } else {
                fourcc.to_string()
            }
        })
        .collect()
}

/// How the payload of a container box starts before its first child.
fn children_start(fourcc: &[u8; 4], source: &dyn ByteSource, payload: u64) -> Option<u64> {
    match fourcc {
        b"moov" | b"trak" | b"mdia" | b"minf" | b"stbl" | b"edts" | b"dinf" | b"mvex" | b"moof"
        | b"traf" | b"udta" | b"mfra" | b"tref" | b"sinf" | b"schi" => Some(0),
        // Sample descriptions and data references: a full-box header and an entry count.
        b"stsd" | b"dref" => Some(8),
        // ISO `meta` is a full box; QuickTime's `meta` is a plain container. A plain
        // container's first four bytes are its first child's size, never zero.
        b"meta" => {
            let mut first = [0u8; 4];
            source.read_exact_at(payload, &mut first).ok()?;
            Some(if first == [0; 4] { 4 } else { 0 })
        }
        _ => None,
    }
}

/// Reads the header of the box at `pos`, which must end by `end`.
fn read_header(
    source: &dyn ByteSource,
    pos: u64,
    end: u64,
    depth: usize,
) -> Result<(FourCc, u64, u64, bool), (FourCc, String)> {
    let remaining = end - pos;
    let mut head = [0u8; 8];
    if remaining < 8 || source.read_exact_at(pos, &mut head).is_err() {
        return Err((
            FourCc(*b"????"),
            format!("{remaining} trailing bytes, too few for a box header (8 bytes)"),
        ));
    }
    let size32 = u32::from_be_bytes([head[0], head[1], head[2], head[3]]);
    let fourcc = FourCc([head[4], head[5], head[6], head[7]]);
    let (mut header_size, size, large) = match size32 {
        0 if depth == 0 => (8, remaining, false),
        0 => {
            return Err((
                fourcc,
                "size 0 (\"extends to the end of the file\") is only allowed for a top-level box"
                    .to_owned(),
            ));
        }
        1 => {
            let mut large = [0u8; 8];
            if remaining < 16 || source.read_exact_at(pos + 8, &mut large).is_err() {
                return Err((fourcc, "64-bit size field cut off".to_owned()));
            }
            (16, u64::from_be_bytes(large), true)
        }
        n => (8, u64::from(n), false),
    };
    if fourcc.0 == *b"uuid" {
        header_size += 16;
    }
    if size < header_size {
        return Err((
            fourcc,
            format!("declared size {size} is smaller than its own header ({header_size} bytes)"),
        ));
    }
    Ok((fourcc, header_size, size, large))
}

/// Walks the boxes in `start..end`.
fn walk(source: &dyn ByteSource, start: u64, end: u64, depth: usize) -> Vec<BoxNode> {
    let mut nodes = Vec::new();
    let mut pos = start;
    while pos < end {
        let (fourcc, header_size, size, large_size) = match read_header(source, pos, end, depth) {
            Ok(header) => header,
            Err((fourcc, error)) => {
                nodes.push(BoxNode {
                    fourcc,
                    offset: pos,
                    header_size: 0,
                    size: end - pos,
                    large_size: false,
                    children: Vec::new(),
                    error: Some(error),
                });
                break;
            }
        };
        let mut node = BoxNode {
            fourcc,
            offset: pos,
            header_size,
            size,
            large_size,
            children: Vec::new(),
            error: None,
        };
        let available = node.available_size(end);
        let overruns = available < size;
        if overruns {
            node.error = Some(if depth == 0 {
                format!(
                    "box claims {size} bytes but only {available} remain in the file (truncated?)"
                )
            } else {
                format!("box claims {size} bytes but its parent has only {available} left")
            });
        }
        let payload = pos + header_size;
        let box_end = pos + available;
        if let Some(skip) = children_start(&fourcc.0, source, payload) {
            if depth + 1 >= MAX_DEPTH {
                node.error
                    .get_or_insert_with(|| format!("nesting deeper than {MAX_DEPTH} levels"));
            } else if payload + skip <= box_end {
                let entries_are_opaque = matches!(&fourcc.0, b"stsd" | b"dref");
                node.children = if entries_are_opaque {
                    walk_flat(source, payload + skip, box_end)
                } else {
                    walk(source, payload + skip, box_end, depth + 1)
                };
            }
        }
        nodes.push(node);
        if overruns {
            break;
        }
        pos += size;
    }
    nodes
}

/// Walks entries (sample entries, data references) without descending into them.
fn walk_flat(source: &dyn ByteSource, start: u64, end: u64) -> Vec<BoxNode> {
    let mut nodes = Vec::new();
    let mut pos = start;
    while pos < end {
        match read_header(source, pos, end, 1) {
            Ok((fourcc, header_size, size, large_size)) => {
                let available = size.min(end - pos);
                let error = (available < size).then(|| {
                    format!("entry claims {size} bytes but its parent has only {available} left")
                });
                let stop = error.is_some();
                nodes.push(BoxNode {
                    fourcc,
                    offset: pos,
                    header_size,
                    size,
                    large_size,
                    children: Vec::new(),
                    error,
                });
                if stop {
                    break;
                }
                pos += size;
            }
            Err((fourcc, error)) => {
                nodes.push(BoxNode {
                    fourcc,
                    offset: pos,
                    header_size: 0,
                    size: end - pos,
                    large_size: false,
                    children: Vec::new(),
                    error: Some(error),
                });
                break;
            }
        }
    }
    nodes
}
