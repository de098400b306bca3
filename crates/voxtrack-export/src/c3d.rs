//! `track.c3d`: the canonical joints as C3D 3D points, written by our own writer, and a
//! small reader for what it writes.
//!
//! Our own writer because `c3dio` 0.8.0 panicked creating a file from scratch (see the
//! shared CRATES notes). The file is checked by reading back here ([`read_c3d`]) and by
//! `scripts/check_c3d.py` with the Python `c3d` and `ezc3d` packages.
//!
//! # Layout and conventions
//! - 512-byte blocks, Intel byte order (processor type 84), IEEE float data
//!   (negative scale factor); block 1 the header, blocks 2… the parameters, then the data.
//! - 16 points, labelled with the canonical names (`pelvis`, …), in **millimetres**, world
//!   axes (**z up**, as C3D labs usually are; `POINT:X_SCREEN = +X`, `POINT:Y_SCREEN = +Z`).
//! - Each point is `x y z residual` (4 × f32). A tracked point has residual 0 (in C3D: a
//!   computed, not directly measured, point); a lost frame's points have residual −1
//!   (invalid) and zero coordinates.
//! - No analog data (`ANALOG:USED = 0`). Frame numbers run from 1.
//! - At most [`C3D_MAX_FRAMES`] frames (the header's 16-bit frame number).
//!
//! # Valid after every frame
//! Each frame is written (with zero padding to the end of its block) before the two frame
//! counts (`POINT:FRAMES`, then the header's last frame) are rewritten in place. Readers
//! read as many frames as the counts say, so between those writes the file is a valid
//! file of the previous frame count with a few ignored bytes after it.

use crate::ExportError;
use crate::target::{ExportFrame, Target, check_fps, check_frame, create_file};
use std::fs::File;
use std::io::{Seek, Write};
use std::path::Path;
use voxtrack_core::{CANONICAL_JOINT_COUNT, CanonicalJoint};

/// Bytes per C3D block.
pub const C3D_BLOCK_BYTES: usize = 512;
/// The most frames a file can hold (16-bit frame numbers from 1).
pub const C3D_MAX_FRAMES: usize = u16::MAX as usize;
/// The parameter section's key byte, also the header's second byte.
const C3D_KEY: u8 = 0x50;
/// Processor type: Intel (little-endian, IEEE floats).
const PROCESSOR_INTEL: u8 = 84;
/// Millimetres per metre (C3D files are in millimetres).
pub const C3D_MM_PER_M: f64 = 1000.0;
/// Bytes of one frame: 16 points of (x, y, z, residual) f32.
const FRAME_BYTES: usize = CANONICAL_JOINT_COUNT * 16;

/// Parameter data types (the C3D type byte).
const TYPE_CHAR: i8 = -1;
const TYPE_INT16: i8 = 2;
const TYPE_FLOAT: i8 = 4;

/// Builds the parameter section.
struct Params {
    bytes: Vec<u8>,
}

impl Params {
    fn group(&mut self, id: u8, name: &str, description: &str) {
        self.bytes.push(name.len() as u8);
        self.bytes.push((-(id as i8)) as u8);
        self.bytes.extend_from_slice(name.as_bytes());
        let next = 2 + 1 + description.len();
        self.bytes.extend_from_slice(&(next as i16).to_le_bytes());
        self.bytes.push(description.len() as u8);
        self.bytes.extend_from_slice(description.as_bytes());
    }

    /// Adds a parameter; returns the offset of its data within `bytes`.
    fn param(
        &mut self,
        group: u8,
        name: &str,
        kind: i8,
        dims: &[u8],
        data: &[u8],
        description: &str,
    ) -> usize {
        self.bytes.push(name.len() as u8);
        self.bytes.push(group);
        self.bytes.extend_from_slice(name.as_bytes());
        let next = 2 + 1 + 1 + dims.len() + data.len() + 1 + description.len();
        self.bytes.extend_from_slice(&(next as i16).to_le_bytes());
        self.bytes.push(kind as u8);
        self.bytes.push(dims.len() as u8);
        self.bytes.extend_from_slice(dims);
        let at = self.bytes.len();
        self.bytes.extend_from_slice(data);
        self.bytes.push(description.len() as u8);
        self.bytes.extend_from_slice(description.as_bytes());
        at
    }

    fn int16(&mut self, group: u8, name: &str, value: i16, description: &str) -> usize {
        self.param(group, name, TYPE_INT16, &[], &value.to_le_bytes(), description)
    }

    fn float(&mut self, group: u8, name: &str, value: f32, description: &str) -> usize {
        self.param(group, name, TYPE_FLOAT, &[], &value.to_le_bytes(), description)
    }

    /// A character array of `texts`, each padded with spaces to the longest.
    fn strings(&mut self, group: u8, name: &str, texts: &[&str], description: &str) {
        let len = texts.iter().map(|t| t.len()).max().unwrap_or(0).max(1);
        let mut data = Vec::with_capacity(len * texts.len());
        for t in texts {
            data.extend_from_slice(t.as_bytes());
            data.extend(std::iter::repeat_n(b' ', len - t.len()));
        }
        self.param(group, name, TYPE_CHAR, &[len as u8, texts.len() as u8], &data, description);
    }

    fn string(&mut self, group: u8, name: &str, text: &str, description: &str) {
        self.param(group, name, TYPE_CHAR, &[text.len() as u8], text.as_bytes(), description);
    }
}

/// Writes a C3D file one frame at a time.
#[derive(Debug)]
pub struct C3dWriter<W: Write + Seek> {
    target: Target<W>,
    /// Byte offset of `POINT:FRAMES`'s value.
    frames_param_pos: u64,
    /// Byte offset of the first frame.
    data_pos: u64,
    frames: usize,
    last_index: Option<usize>,
}

impl C3dWriter<File> {
    /// Creates `path` and writes header and parameters.
    pub fn create(path: &Path, fps: f64) -> Result<Self, ExportError> {
        let file = create_file(path)?;
        Self::new(file, path.display().to_string(), fps)
    }
}

impl<W: Write + Seek> C3dWriter<W> {
    /// Writes header and parameters to `inner` (positioned at its start); `name` names it
    /// in errors.
    pub fn new(inner: W, name: impl Into<String>, fps: f64) -> Result<Self, ExportError> {
        let mut target = Target::new(inner, name);
        check_fps(&target.name, fps)?;
        let rate = fps as f32;
        let labels = CanonicalJoint::ALL.map(CanonicalJoint::name);
        // Group ids: POINT 1, ANALOG 2, MANUFACTURER 3.
        let mut p = Params { bytes: vec![1, C3D_KEY, 0, PROCESSOR_INTEL] };
        p.group(1, "POINT", "3-D point parameters");
        p.int16(1, "USED", CANONICAL_JOINT_COUNT as i16, "points per frame");
        p.float(1, "SCALE", -1.0, "negative: float data");
        p.float(1, "RATE", rate, "frames per second");
        let data_start_pos = p.int16(1, "DATA_START", 0, "first block of point data");
        let frames_pos = p.int16(1, "FRAMES", 0, "frames in the file");
        p.strings(1, "LABELS", &labels, "canonical joint names");
        p.strings(1, "DESCRIPTIONS", &labels.map(|_| "voxtrack canonical joint"), "point descriptions");
        p.string(1, "UNITS", "mm", "point units");
        p.string(1, "X_SCREEN", "+X", "screen right axis");
        p.string(1, "Y_SCREEN", "+Z", "screen up axis");
        p.group(2, "ANALOG", "analog data (none)");
        p.int16(2, "USED", 0, "analog channels");
        p.float(2, "RATE", rate, "analog samples per second");
        p.float(2, "GEN_SCALE", 1.0, "general analog scale");
        p.group(3, "MANUFACTURER", "who wrote the file");
        p.string(3, "COMPANY", "voxtrack", "writer");
        p.string(3, "SOFTWARE", "voxtrack-export", "writer");
        // The last item points nowhere (offset 0 ends the section for readers that look).
        let blocks = p.bytes.len().div_ceil(C3D_BLOCK_BYTES).max(1);
        p.bytes.resize(blocks * C3D_BLOCK_BYTES, 0);
        p.bytes[2] = blocks as u8;
        let data_block = 2 + blocks;
        p.bytes[data_start_pos..data_start_pos + 2].copy_from_slice(&(data_block as u16).to_le_bytes());

        let mut header = vec![0u8; C3D_BLOCK_BYTES];
        header[0] = 2;
        header[1] = C3D_KEY;
        put_u16(&mut header, 2, CANONICAL_JOINT_COUNT as u16);
        put_u16(&mut header, 3, 0); // analog measurements per frame
        put_u16(&mut header, 4, 1); // first frame
        put_u16(&mut header, 5, 0); // last frame: none yet
        put_u16(&mut header, 6, 0); // max interpolation gap
        header[12..16].copy_from_slice(&(-1.0f32).to_le_bytes());
        put_u16(&mut header, 9, data_block as u16);
        // Analog samples per frame: ANALOG:RATE / POINT:RATE (readers check it), with 0 channels.
        put_u16(&mut header, 10, 1);
        header[20..24].copy_from_slice(&rate.to_le_bytes());

        let mut bytes = header;
        bytes.extend_from_slice(&p.bytes);
        target.write_at(0, &bytes, "writing header and parameters")?;
        Ok(Self {
            target,
            frames_param_pos: (C3D_BLOCK_BYTES + frames_pos) as u64,
            data_pos: ((data_block - 1) * C3D_BLOCK_BYTES) as u64,
            frames: 0,
            last_index: None,
        })
    }

    /// Appends one frame, then rewrites the frame counts.
    pub fn write_frame(&mut self, frame: &ExportFrame) -> Result<(), ExportError> {
        check_frame(&self.target.name, self.last_index, frame)?;
        if self.frames >= C3D_MAX_FRAMES {
            return Err(ExportError::TooManyFrames {
                file: self.target.name.clone(),
                format: "C3D",
                max: C3D_MAX_FRAMES,
                index: frame.index,
            });
        }
        let start = self.data_pos as usize + self.frames * FRAME_BYTES;
        let end = start + FRAME_BYTES;
        let padded = end.div_ceil(C3D_BLOCK_BYTES) * C3D_BLOCK_BYTES;
        let mut bytes = Vec::with_capacity(padded - start);
        for k in 0..CANONICAL_JOINT_COUNT {
            let (xyz, residual) = match frame.tracked_joints() {
                Some(p) => (p.positions[k].coords * C3D_MM_PER_M, 0.0f32),
                None => (nalgebra::Vector3::zeros(), -1.0f32),
            };
            for v in xyz.iter() {
                bytes.extend_from_slice(&(*v as f32).to_le_bytes());
            }
            bytes.extend_from_slice(&residual.to_le_bytes());
        }
        bytes.resize(padded - start, 0);
        let action = format!("writing frame {}", frame.index);
        self.target.write_at(start as u64, &bytes, &action)?;
        self.frames += 1;
        self.last_index = Some(frame.index);
        let count = (self.frames as u16).to_le_bytes();
        self.target.write_at(self.frames_param_pos, &count, &action)?;
        self.target.write_at(8, &count, &action)?;
        Ok(())
    }

    /// Frames written.
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// The output back.
    pub fn into_inner(self) -> W {
        self.target.inner
    }
}

/// Writes 16-bit word `word` (1-based, as the C3D specification numbers them).
fn put_u16(header: &mut [u8], word: usize, value: u16) {
    let at = 2 * (word - 1);
    header[at..at + 2].copy_from_slice(&value.to_le_bytes());
}

/// What [`read_c3d`] gives back.
#[derive(Debug, Clone, PartialEq)]
pub struct C3dData {
    /// `POINT:LABELS`, trailing spaces removed.
    pub labels: Vec<String>,
    /// `POINT:UNITS`.
    pub units: String,
    /// Frames per second (header).
    pub rate_hz: f32,
    /// `frames[f][point]`: coordinates in file units, `None` when the residual is negative.
    pub frames: Vec<Vec<Option<[f32; 3]>>>,
}

/// One parameter as stored.
struct RawParam {
    group: String,
    name: String,
    kind: i8,
    dims: Vec<usize>,
    data: Vec<u8>,
}

/// Reads a float-format, Intel C3D file (the subset [`C3dWriter`] writes); `file` names it
/// in errors. Checks that the header's frame count and `POINT:FRAMES` agree and that the
/// data for every frame is there.
pub fn read_c3d(bytes: &[u8], file: &str) -> Result<C3dData, ExportError> {
    let bad = |offset: usize, what: String| ExportError::C3dRead { file: file.to_string(), offset, what };
    let u16_at = |at: usize| -> Result<u16, ExportError> {
        bytes
            .get(at..at + 2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
            .ok_or_else(|| bad(at, "file ends inside the header".into()))
    };
    let f32_at = |at: usize| -> Result<f32, ExportError> {
        bytes
            .get(at..at + 4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .ok_or_else(|| bad(at, "file ends inside a float".into()))
    };
    if bytes.len() < C3D_BLOCK_BYTES {
        return Err(bad(0, format!("{} bytes: shorter than the header block", bytes.len())));
    }
    if bytes[1] != C3D_KEY {
        return Err(bad(1, format!("key byte is {:#x}, not 0x50", bytes[1])));
    }
    let param_block = bytes[0] as usize;
    let points = u16_at(2)? as usize;
    let analog = u16_at(4)? as usize;
    let first = u16_at(6)? as usize;
    let last = u16_at(8)? as usize;
    let scale = f32_at(12)?;
    let data_block = u16_at(16)? as usize;
    let rate_hz = f32_at(20)?;
    if analog != 0 {
        return Err(bad(4, format!("{analog} analog measurements per frame: not supported")));
    }
    if scale >= 0.0 {
        return Err(bad(12, format!("scale {scale}: integer data is not supported")));
    }
    let frame_count =
        (last + 1).checked_sub(first).ok_or_else(|| bad(8, format!("last frame {last} < first {first}")))?;

    let start = param_block
        .checked_sub(1)
        .map(|b| b * C3D_BLOCK_BYTES)
        .ok_or_else(|| bad(0, "parameter block 0".into()))?;
    let section = bytes.get(start..start + 4).ok_or_else(|| bad(start, "no parameter section".into()))?;
    if section[3] != PROCESSOR_INTEL {
        return Err(bad(start + 3, format!("processor type {}: only Intel (84) is supported", section[3])));
    }
    let mut params = Vec::new();
    let mut groups: Vec<(i8, String)> = Vec::new();
    let mut at = start + 4;
    loop {
        let head = bytes.get(at..at + 2).ok_or_else(|| bad(at, "parameter section ends early".into()))?;
        let name_len = (head[0] as i8).unsigned_abs() as usize;
        let id = head[1] as i8;
        if name_len == 0 || id == 0 {
            break;
        }
        let name_bytes =
            bytes.get(at + 2..at + 2 + name_len).ok_or_else(|| bad(at, "name past the end".into()))?;
        let name = String::from_utf8_lossy(name_bytes).into_owned();
        let offset_pos = at + 2 + name_len;
        let next = u16_at(offset_pos)? as i16;
        if id < 0 {
            groups.push((-id, name));
        } else {
            let mut p = offset_pos + 2;
            let kind = *bytes.get(p).ok_or_else(|| bad(p, "type past the end".into()))? as i8;
            let ndims = *bytes.get(p + 1).ok_or_else(|| bad(p + 1, "dims past the end".into()))? as usize;
            p += 2;
            let dims: Vec<usize> = bytes
                .get(p..p + ndims)
                .ok_or_else(|| bad(p, "dims past the end".into()))?
                .iter()
                .map(|&d| d as usize)
                .collect();
            p += ndims;
            let len = kind.unsigned_abs() as usize * dims.iter().product::<usize>();
            let data =
                bytes.get(p..p + len).ok_or_else(|| bad(p, format!("{name}: data past the end")))?.to_vec();
            params.push((id, RawParam { group: String::new(), name, kind, dims, data }));
        }
        if next <= 0 {
            break;
        }
        at = offset_pos + next as usize;
    }
    let params: Vec<RawParam> = params
        .into_iter()
        .map(|(id, mut p)| {
            p.group = groups.iter().find(|(g, _)| *g == id).map(|(_, n)| n.clone()).unwrap_or_default();
            p
        })
        .collect();
    let find = |group: &str, name: &str| params.iter().find(|p| p.group == group && p.name == name);
    let frames_param = find("POINT", "FRAMES")
        .filter(|p| p.kind == TYPE_INT16 && p.data.len() == 2)
        .map(|p| u16::from_le_bytes([p.data[0], p.data[1]]) as usize)
        .ok_or_else(|| bad(start, "no POINT:FRAMES".into()))?;
    if frames_param != frame_count {
        return Err(bad(8, format!("header says {frame_count} frames, POINT:FRAMES {frames_param}")));
    }
    let text = |p: &RawParam| String::from_utf8_lossy(&p.data).trim_end().to_string();
    let labels = match find("POINT", "LABELS") {
        Some(p) if p.kind == TYPE_CHAR && p.dims.len() == 2 => {
            let len = p.dims[0];
            (0..p.dims[1])
                .map(|k| String::from_utf8_lossy(&p.data[k * len..(k + 1) * len]).trim_end().to_string())
                .collect()
        }
        _ => Vec::new(),
    };
    let units = find("POINT", "UNITS").map(text).unwrap_or_default();

    let data_start = data_block
        .checked_sub(1)
        .map(|b| b * C3D_BLOCK_BYTES)
        .ok_or_else(|| bad(16, "data block 0".into()))?;
    let frame_bytes = points * 16;
    let mut frames = Vec::with_capacity(frame_count.min(1 << 16));
    for f in 0..frame_count {
        let base = data_start + f * frame_bytes;
        let mut row = Vec::with_capacity(points);
        for k in 0..points {
            let at = base + 16 * k;
            let xyz = [f32_at(at)?, f32_at(at + 4)?, f32_at(at + 8)?];
            let residual = f32_at(at + 12)?;
            row.push((residual >= 0.0).then_some(xyz));
        }
        frames.push(row);
    }
    Ok(C3dData { labels, units, rate_hz, frames })
}
