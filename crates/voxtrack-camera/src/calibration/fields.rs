//! Reading typed fields out of a TOML table with errors that name file, camera, field and value.

use nalgebra::{Matrix3, Vector3};
use toml::{Table, Value};

use crate::error::{CameraError, Location};

/// Parses TOML text; a syntax error (a truncated file, say) names its line.
pub(crate) fn parse_toml(text: &str, file: &str) -> Result<Table, CameraError> {
    text.parse::<Table>().map_err(|e| {
        let mut at = Location::file(file);
        if let Some(span) = e.span() {
            at = at.with_line(line_of_offset(text, span.start));
        }
        CameraError::Syntax { at: Box::new(at), message: e.message().trim().to_string() }
    })
}

/// 1-based line of a byte offset.
pub(crate) fn line_of_offset(text: &str, offset: usize) -> usize {
    text.as_bytes().iter().take(offset).filter(|b| **b == b'\n').count() + 1
}

/// The lines of one TOML table in the source text (from its `[header]` to the next one), to
/// give errors a line number: `toml::Table` keeps no positions.
#[derive(Debug, Clone, Default)]
pub(crate) struct TextBlock<'a> {
    /// 1-based line of the header (0 for the top level before any header).
    pub header_line: usize,
    /// The header as written, trimmed (`[[cameras]]`, `[cam_01]`).
    pub header: &'a str,
    /// (1-based line, text) of the block's lines.
    pub lines: Vec<(usize, &'a str)>,
}

impl TextBlock<'_> {
    /// The line where `key = ...` is written in this block.
    fn line_of_key(&self, key: &str) -> Option<usize> {
        self.lines.iter().find_map(|(n, l)| {
            let rest = l.trim_start().strip_prefix(key)?;
            rest.trim_start().starts_with('=').then_some(*n)
        })
    }
}

/// Splits TOML text into blocks at each `[table]` / `[[array]]` header line.
pub(crate) fn text_blocks(text: &str) -> Vec<TextBlock<'_>> {
    let mut blocks = vec![TextBlock::default()];
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim();
        if trimmed.starts_with('[') {
            blocks.push(TextBlock { header_line: i + 1, header: trimmed, lines: Vec::new() });
        } else if let Some(block) = blocks.last_mut() {
            block.lines.push((i + 1, line));
        }
    }
    blocks
}

/// The table name of a `[name]` header (quotes and comments removed).
pub(crate) fn header_name(header: &str) -> Option<&str> {
    let inner = header.strip_prefix('[')?.split(']').next()?.trim();
    Some(inner.trim_matches('"').trim_matches('\''))
}

/// A TOML table seen as one camera's (or the file's) fields.
pub(crate) struct Fields<'a> {
    pub table: &'a Table,
    pub at: Location,
    block: Option<TextBlock<'a>>,
}

impl<'a> Fields<'a> {
    pub fn new(table: &'a Table, at: Location) -> Self {
        Self { table, at, block: None }
    }

    /// Errors will carry line numbers from `block`.
    pub fn with_block(mut self, block: Option<TextBlock<'a>>) -> Self {
        self.block = block;
        self
    }

    /// Where `field` is written (or the table's header line, or no line).
    pub fn locate(&self, field: &str) -> Location {
        match &self.block {
            Some(block) => match block.line_of_key(field) {
                Some(line) => self.at.with_line(line),
                None if block.header_line > 0 => self.at.with_line(block.header_line),
                None => self.at.clone(),
            },
            None => self.at.clone(),
        }
    }

    fn invalid(&self, field: &str, value: &Value, reason: &str) -> CameraError {
        CameraError::InvalidValue {
            at: Box::new(self.locate(field)),
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// Errors on keys outside `allowed`.
    pub fn deny_unknown(&self, allowed: &[&str]) -> Result<(), CameraError> {
        match self.table.iter().find(|(k, _)| !allowed.contains(&k.as_str())) {
            Some((key, value)) => Err(CameraError::InvalidValue {
                at: Box::new(self.locate(key)),
                field: key.clone(),
                value: value.to_string(),
                reason: format!("unknown field (expected one of {})", allowed.join(", ")),
            }),
            None => Ok(()),
        }
    }

    pub fn get(&self, field: &str) -> Result<&'a Value, CameraError> {
        self.table.get(field).ok_or_else(|| CameraError::MissingField {
            at: Box::new(self.locate(field)),
            field: field.into(),
        })
    }

    pub fn string(&self, field: &str) -> Result<String, CameraError> {
        let value = self.get(field)?;
        value.as_str().map(str::to_string).ok_or_else(|| self.invalid(field, value, "expected a string"))
    }

    /// A finite number (TOML integer or float).
    pub fn f64(&self, field: &str) -> Result<f64, CameraError> {
        let value = self.get(field)?;
        self.number(field, value)
    }

    pub fn opt_f64(&self, field: &str) -> Result<Option<f64>, CameraError> {
        self.table.get(field).map(|v| self.number(field, v)).transpose()
    }

    fn number(&self, field: &str, value: &Value) -> Result<f64, CameraError> {
        let x = match value {
            Value::Float(x) => *x,
            Value::Integer(i) => *i as f64,
            _ => return Err(self.invalid(field, value, "expected a number")),
        };
        if x.is_finite() { Ok(x) } else { Err(self.invalid(field, value, "must be finite")) }
    }

    /// A pixel count: a positive integer (or a float with an integral value, as Pose2Sim writes).
    pub fn dimension(&self, field: &str, value: &Value) -> Result<u32, CameraError> {
        let x = self.number(field, value)?;
        if x >= 1.0 && x.fract() == 0.0 && x <= f64::from(u32::MAX) {
            Ok(x as u32)
        } else {
            Err(self.invalid(field, value, "image size must be a positive whole number of pixels"))
        }
    }

    pub fn bool_or(&self, field: &str, default: bool) -> Result<bool, CameraError> {
        match self.table.get(field) {
            None => Ok(default),
            Some(Value::Boolean(b)) => Ok(*b),
            Some(value) => Err(self.invalid(field, value, "expected true or false")),
        }
    }

    /// An array of finite numbers whose length is one of `lengths`.
    pub fn numbers(&self, field: &str, lengths: &[usize]) -> Result<Vec<f64>, CameraError> {
        let value = self.get(field)?;
        self.numbers_of(field, value, lengths)
    }

    fn numbers_of(&self, field: &str, value: &Value, lengths: &[usize]) -> Result<Vec<f64>, CameraError> {
        let array =
            value.as_array().ok_or_else(|| self.invalid(field, value, "expected an array of numbers"))?;
        if !lengths.contains(&array.len()) {
            return Err(CameraError::WrongSize {
                at: Box::new(self.locate(field)),
                field: field.into(),
                expected: lengths.iter().map(usize::to_string).collect::<Vec<_>>().join(" or "),
                actual: array.len(),
            });
        }
        array.iter().map(|v| self.number(field, v)).collect()
    }

    pub fn vector3(&self, field: &str) -> Result<Vector3<f64>, CameraError> {
        let v = self.numbers(field, &[3])?;
        Ok(Vector3::new(v[0], v[1], v[2]))
    }

    /// A 3×3 matrix written as three rows of three numbers.
    pub fn matrix3(&self, field: &str) -> Result<Matrix3<f64>, CameraError> {
        let value = self.get(field)?;
        let rows =
            value.as_array().ok_or_else(|| self.invalid(field, value, "expected 3 rows of 3 numbers"))?;
        let wrong_size = |actual: usize| CameraError::WrongSize {
            at: Box::new(self.locate(field)),
            field: field.into(),
            expected: "3x3".into(),
            actual,
        };
        if rows.len() != 3 {
            return Err(wrong_size(rows.len()));
        }
        let mut m = Matrix3::zeros();
        for (i, row) in rows.iter().enumerate() {
            let row =
                row.as_array().ok_or_else(|| self.invalid(field, value, "expected 3 rows of 3 numbers"))?;
            if row.len() != 3 {
                let total = rows.iter().map(|r| r.as_array().map_or(1, Vec::len)).sum();
                return Err(wrong_size(total));
            }
            for (j, v) in row.iter().enumerate() {
                m[(i, j)] = self.number(field, v)?;
            }
        }
        Ok(m)
    }
}

/// A TOML string literal (quoted, escaped).
pub(crate) fn toml_string(s: &str) -> String {
    Value::String(s.to_string()).to_string()
}

/// A float as TOML: the shortest text that reads back to the same `f64`, always with a `.` or
/// exponent so it stays a float.
pub(crate) fn toml_float(x: f64) -> String {
    let s = format!("{x:?}");
    if s.contains(['.', 'e', 'E']) || !x.is_finite() { s } else { format!("{s}.0") }
}

pub(crate) fn toml_floats(values: &[f64]) -> String {
    let items: Vec<String> = values.iter().map(|v| toml_float(*v)).collect();
    format!("[{}]", items.join(", "))
}

pub(crate) fn toml_matrix3(m: &Matrix3<f64>) -> String {
    let rows: Vec<String> = (0..3).map(|i| toml_floats(&[m[(i, 0)], m[(i, 1)], m[(i, 2)]])).collect();
    format!("[{}]", rows.join(", "))
}
