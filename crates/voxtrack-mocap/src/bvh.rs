//! BVH text: reading (our own parser) and writing.
//!
//! Why not `bvh_anim` (0.4.0): it stores channel values as `f32` (a write → read → FK round
//! trip at 1e-9 m needs `f64`), and its errors do not carry the offending value or the file
//! name. BVH is small enough that a line-aware parser with precise errors is simpler.
//!
//! Grammar accepted: `HIERARCHY`, one or more `ROOT` blocks (`OFFSET`, optional `CHANNELS n
//! names…`, nested `JOINT` / `End Site` blocks; braces may share a line with other tokens),
//! `MOTION`, `Frames: N`, `Frame Time: T`, then exactly N lines of values, one frame per line.
//! Position channels *replace* the matching component of the joint's `OFFSET` (the Bandai
//! Namco files repeat the offsets in their per-joint position channels; adding would double
//! every bone).

use crate::MocapError;
use crate::motion::{BvhJoint, Channel, Motion, MotionOptions};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::Path;

/// Deepest joint nesting accepted (guards the recursive parser against hostile input).
pub const MAX_HIERARCHY_DEPTH: usize = 256;

/// Name used for text that did not come from a file.
pub const STRING_SOURCE: &str = "<string>";

impl Motion {
    /// Reads a BVH file with default [`MotionOptions`] (scale by skeleton kind, the clip's own floor).
    pub fn from_bvh_file(path: impl AsRef<Path>) -> Result<Self, MocapError> {
        Self::from_bvh_file_with(path, &MotionOptions::default())
    }

    /// Reads a BVH file with explicit options.
    pub fn from_bvh_file_with(path: impl AsRef<Path>, options: &MotionOptions) -> Result<Self, MocapError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| MocapError::Io { path: path.to_path_buf(), source })?;
        Self::from_bvh_str_named(&text, &path.display().to_string(), options)
    }

    /// Parses BVH text with default options; errors name the source `"<string>"`.
    pub fn from_bvh_str(text: &str) -> Result<Self, MocapError> {
        Self::from_bvh_str_named(text, STRING_SOURCE, &MotionOptions::default())
    }

    /// Parses BVH text; `source_name` is used in errors and kept as [`Motion::source_name`].
    pub fn from_bvh_str_named(
        text: &str,
        source_name: &str,
        options: &MotionOptions,
    ) -> Result<Self, MocapError> {
        let parsed = parse(text, source_name)?;
        Motion::new(source_name, parsed.joints, parsed.frame_time_secs, parsed.values, options)
    }

    /// The motion as BVH text (file units, y up, as stored). Numbers are written in Rust's
    /// shortest round-trip form, so reading the text back gives bit-identical values.
    /// End Sites come back named `<parent>_end` (`_end2`, … for a second one) whatever
    /// their name here.
    pub fn to_bvh_string(&self) -> String {
        let joints = self.joints();
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); joints.len()];
        for (i, j) in joints.iter().enumerate() {
            if let Some(p) = j.parent
                && let Some(c) = children.get_mut(p)
            {
                c.push(i);
            }
        }
        let mut out = String::from("HIERARCHY\n");
        // Iterative depth-first walk: (joint, depth, entering?).
        let mut stack: Vec<(usize, usize, bool)> =
            (0..joints.len()).rev().filter(|&i| joints[i].parent.is_none()).map(|i| (i, 0, true)).collect();
        while let Some((i, depth, entering)) = stack.pop() {
            let joint = &joints[i];
            let indent = "\t".repeat(depth);
            if !entering {
                let _ = writeln!(out, "{indent}}}");
                continue;
            }
            let o = joint.offset;
            if joint.end_site {
                let _ = writeln!(
                    out,
                    "{indent}End Site\n{indent}{{\n{indent}\tOFFSET {} {} {}\n{indent}}}",
                    o.x, o.y, o.z
                );
                continue;
            }
            let keyword = if joint.parent.is_none() { "ROOT" } else { "JOINT" };
            let _ = writeln!(out, "{indent}{keyword} {}\n{indent}{{", joint.name);
            let _ = writeln!(out, "{indent}\tOFFSET {} {} {}", o.x, o.y, o.z);
            let _ = write!(out, "{indent}\tCHANNELS {}", joint.channels.len());
            for c in &joint.channels {
                let _ = write!(out, " {}", c.name());
            }
            out.push('\n');
            stack.push((i, depth, false));
            for &c in children[i].iter().rev() {
                stack.push((c, depth + 1, true));
            }
        }
        let _ =
            writeln!(out, "MOTION\nFrames: {}\nFrame Time: {}", self.frame_count(), self.frame_time_secs());
        for frame in 0..self.frame_count() {
            if let Some(values) = self.frame(frame) {
                for (k, v) in values.iter().enumerate() {
                    if k > 0 {
                        out.push(' ');
                    }
                    let _ = write!(out, "{v}");
                }
            }
            out.push('\n');
        }
        out
    }

    /// Writes [`Self::to_bvh_string`] to a file.
    pub fn write_bvh(&self, path: impl AsRef<Path>) -> Result<(), MocapError> {
        let path = path.as_ref();
        std::fs::write(path, self.to_bvh_string())
            .map_err(|source| MocapError::Io { path: path.to_path_buf(), source })
    }
}

/// The raw content of a BVH file.
struct ParsedBvh {
    joints: Vec<BvhJoint>,
    frame_time_secs: f64,
    values: Vec<f64>,
}

struct Tokens<'a> {
    file: &'a str,
    tokens: Vec<(usize, &'a str)>,
    pos: usize,
    last_line: usize,
}

/// Splits a line into whitespace-separated tokens, with `{` and `}` always on their own.
fn push_tokens<'a>(line_no: usize, line: &'a str, out: &mut Vec<(usize, &'a str)>) {
    for word in line.split_whitespace() {
        let mut rest = word;
        while !rest.is_empty() {
            match rest.find(['{', '}']) {
                Some(0) => {
                    out.push((line_no, &rest[..1]));
                    rest = &rest[1..];
                }
                Some(k) => {
                    out.push((line_no, &rest[..k]));
                    rest = &rest[k..];
                }
                None => {
                    out.push((line_no, rest));
                    rest = "";
                }
            }
        }
    }
}

impl<'a> Tokens<'a> {
    fn next(&mut self, expected: &'static str) -> Result<(usize, &'a str), MocapError> {
        let t = self.tokens.get(self.pos).copied().ok_or(MocapError::BvhUnexpectedEof {
            file: self.file.to_string(),
            line: self.last_line,
            expected,
        })?;
        self.pos += 1;
        Ok(t)
    }

    fn peek(&self) -> Option<&'a str> {
        self.tokens.get(self.pos).map(|t| t.1)
    }

    fn expect(&mut self, keyword: &'static str) -> Result<usize, MocapError> {
        let (line, tok) = self.next(keyword)?;
        if tok == keyword {
            Ok(line)
        } else {
            Err(MocapError::BvhUnexpected {
                file: self.file.to_string(),
                line,
                expected: keyword,
                found: tok.to_string(),
            })
        }
    }

    fn number(&mut self, field: impl Fn() -> String) -> Result<f64, MocapError> {
        let (line, tok) = self.next("a number")?;
        parse_finite(self.file, line, tok, field)
    }

    fn offset(&mut self, joint: &str) -> Result<Vector3<f64>, MocapError> {
        self.expect("OFFSET")?;
        let mut v = Vector3::zeros();
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            v[k] = self.number(|| format!("OFFSET {axis} of {joint}"))?;
        }
        Ok(v)
    }

    /// Parses a `ROOT`/`JOINT` block after its keyword; pushes it and its subtree.
    fn joint(
        &mut self,
        parent: Option<usize>,
        depth: usize,
        joints: &mut Vec<BvhJoint>,
    ) -> Result<(), MocapError> {
        let (line, name) = self.next("a joint name")?;
        if depth > MAX_HIERARCHY_DEPTH || name == "{" || name == "}" {
            return Err(MocapError::BvhUnexpected {
                file: self.file.to_string(),
                line,
                expected: if depth > MAX_HIERARCHY_DEPTH {
                    "at most MAX_HIERARCHY_DEPTH nested joints"
                } else {
                    "a joint name"
                },
                found: name.to_string(),
            });
        }
        if joints.iter().any(|j| j.name == name) {
            return Err(MocapError::BvhUnexpected {
                file: self.file.to_string(),
                line,
                expected: "a joint name not used before",
                found: name.to_string(),
            });
        }
        self.expect("{")?;
        let offset = self.offset(name)?;
        let mut channels = Vec::new();
        if self.peek() == Some("CHANNELS") {
            self.pos += 1;
            let (line, tok) = self.next("a channel count")?;
            let count: usize = tok.parse().map_err(|_| MocapError::BvhBadNumber {
                file: self.file.to_string(),
                line,
                field: format!("CHANNELS count of {name}"),
                value: tok.to_string(),
            })?;
            if count > Channel::ALL.len() * 2 {
                return Err(MocapError::BvhOutOfRange {
                    file: self.file.to_string(),
                    line,
                    field: "CHANNELS count",
                    requirement: "at most 12",
                    value: tok.to_string(),
                });
            }
            for _ in 0..count {
                let (line, tok) = self.next("a channel name")?;
                let channel = Channel::from_name(tok).ok_or_else(|| MocapError::BvhUnknownChannel {
                    file: self.file.to_string(),
                    line,
                    joint: name.to_string(),
                    value: tok.to_string(),
                })?;
                channels.push(channel);
            }
        }
        let index = joints.len();
        joints.push(BvhJoint { name: name.to_string(), parent, offset, channels, end_site: false });
        loop {
            let (line, tok) = self.next("JOINT, End Site or }")?;
            match tok {
                "JOINT" => self.joint(Some(index), depth + 1, joints)?,
                "End" => {
                    self.expect("Site")?;
                    self.expect("{")?;
                    // `<parent>_end`, then `<parent>_end2`, … if a joint has several.
                    let mut end_name = format!("{name}_end");
                    let mut k = 1;
                    while joints.iter().any(|j| j.name == end_name) {
                        k += 1;
                        end_name = format!("{name}_end{k}");
                    }
                    let offset = self.offset(&end_name)?;
                    self.expect("}")?;
                    joints.push(BvhJoint {
                        name: end_name,
                        parent: Some(index),
                        offset,
                        channels: Vec::new(),
                        end_site: true,
                    });
                }
                "}" => return Ok(()),
                other => {
                    return Err(MocapError::BvhUnexpected {
                        file: self.file.to_string(),
                        line,
                        expected: if Channel::from_name(other).is_some() {
                            "JOINT, End Site or } (more channel names than the CHANNELS count?)"
                        } else {
                            "JOINT, End Site or }"
                        },
                        found: other.to_string(),
                    });
                }
            }
        }
    }
}

fn parse_finite(file: &str, line: usize, tok: &str, field: impl Fn() -> String) -> Result<f64, MocapError> {
    let v: f64 = tok.parse().map_err(|_| MocapError::BvhBadNumber {
        file: file.to_string(),
        line,
        field: field(),
        value: tok.to_string(),
    })?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(MocapError::BvhNonFinite { file: file.to_string(), line, field: field(), value: tok.to_string() })
    }
}

fn parse(text: &str, file: &str) -> Result<ParsedBvh, MocapError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // 1-based line numbers; `str::lines` already drops "\r\n".
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let mut tokens = Vec::new();
    let mut motion_line = None;
    let mut last_line = 0;
    for (no, line) in lines.by_ref() {
        last_line = no;
        if line.split_whitespace().next() == Some("MOTION") {
            if let Some(extra) = line.split_whitespace().nth(1) {
                return Err(MocapError::BvhUnexpected {
                    file: file.to_string(),
                    line: no,
                    expected: "end of line after MOTION",
                    found: extra.to_string(),
                });
            }
            motion_line = Some(no);
            break;
        }
        push_tokens(no, line, &mut tokens);
    }
    let mut toks = Tokens { file, tokens, pos: 0, last_line };
    toks.expect("HIERARCHY")?;
    let mut joints = Vec::new();
    while toks.peek().is_some() {
        toks.expect("ROOT")?;
        toks.joint(None, 0, &mut joints)?;
    }
    let Some(motion_line) = motion_line else {
        return Err(MocapError::BvhUnexpectedEof {
            file: file.to_string(),
            line: last_line,
            expected: if joints.is_empty() { "ROOT" } else { "MOTION" },
        });
    };
    if joints.is_empty() {
        return Err(MocapError::BvhUnexpected {
            file: file.to_string(),
            line: motion_line,
            expected: "ROOT",
            found: "MOTION".into(),
        });
    }
    let channel_names: Vec<String> = joints
        .iter()
        .flat_map(|j| j.channels.iter().map(move |c| format!("{} {}", j.name, c.name())))
        .collect();
    let channel_count = channel_names.len();
    if channel_count == 0 {
        return Err(MocapError::BvhUnexpected {
            file: file.to_string(),
            line: motion_line,
            expected: "a hierarchy with at least one channel before MOTION",
            found: "MOTION".into(),
        });
    }

    let mut content = lines.filter(|(_, l)| !l.trim().is_empty());
    let mut last_line = motion_line;
    let mut header = |key: &'static str| -> Result<(usize, &str), MocapError> {
        let (no, line) = content.next().ok_or(MocapError::BvhUnexpectedEof {
            file: file.to_string(),
            line: last_line,
            expected: key,
        })?;
        last_line = no;
        let rest = line.trim().strip_prefix(key).and_then(|r| r.trim_start().strip_prefix(':')).ok_or_else(
            || MocapError::BvhUnexpected {
                file: file.to_string(),
                line: no,
                expected: key,
                found: line.trim().chars().take(60).collect(),
            },
        )?;
        Ok((no, rest.trim()))
    };
    let (no, frames_text) = header("Frames")?;
    let frame_count: usize = frames_text.parse().map_err(|_| MocapError::BvhBadNumber {
        file: file.to_string(),
        line: no,
        field: "Frames".into(),
        value: frames_text.to_string(),
    })?;
    let (no, time_text) = header("Frame Time")?;
    let frame_time_secs = parse_finite(file, no, time_text, || "Frame Time".into())?;
    if frame_time_secs <= 0.0 {
        return Err(MocapError::BvhOutOfRange {
            file: file.to_string(),
            line: no,
            field: "Frame Time",
            requirement: "positive",
            value: time_text.to_string(),
        });
    }
    let mut last_line = no;
    // Cap the reservation: the header's count is untrusted.
    let mut values = Vec::with_capacity(channel_count * frame_count.min(1 << 16));
    for frame in 0..frame_count {
        let (no, line) = content.next().ok_or(MocapError::BvhTruncated {
            file: file.to_string(),
            line: last_line,
            declared: frame_count,
            found: frame,
        })?;
        last_line = no;
        let found = line.split_whitespace().count();
        if found != channel_count {
            return Err(MocapError::BvhChannelCount {
                file: file.to_string(),
                line: no,
                frame,
                expected: channel_count,
                found,
            });
        }
        for (k, tok) in line.split_whitespace().enumerate() {
            values.push(parse_finite(file, no, tok, || format!("frame {frame}, {}", channel_names[k]))?);
        }
    }
    if let Some((no, line)) = content.next() {
        return Err(MocapError::BvhExtraData {
            file: file.to_string(),
            line: no,
            declared: frame_count,
            value: line.trim().chars().take(60).collect(),
        });
    }
    Ok(ParsedBvh { joints, frame_time_secs, values })
}
