//! Precision, recall and F-measure of masks against truth masks.

use crate::SilhouetteError;
use serde::Serialize;
use voxtrack_core::Mask;

/// Scores of a mask against its truth.
///
/// `precision = TP / (TP + FP)`, `recall = TP / (TP + FN)`, `f = 2PR / (P + R)`; a ratio
/// whose denominator is 0 is 1 (nothing predicted / nothing to find), and `f` is 0 when
/// `P + R = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quality {
    /// Fraction of predicted pixels that are true.
    pub precision: f64,
    /// Fraction of true pixels that are predicted.
    pub recall: f64,
    /// Harmonic mean of precision and recall.
    pub f: f64,
}

/// Pixel counts that sum over frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct QualityCounts {
    /// Predicted and true.
    pub true_positive: u64,
    /// Predicted, not true.
    pub false_positive: u64,
    /// True, not predicted.
    pub false_negative: u64,
}

impl QualityCounts {
    /// Adds one mask/truth pair.
    pub fn add(&mut self, mask: &Mask, truth: &Mask) -> Result<(), SilhouetteError> {
        if (mask.width(), mask.height()) != (truth.width(), truth.height()) {
            return Err(SilhouetteError::MaskSize {
                expected_width: truth.width(),
                expected_height: truth.height(),
                actual_width: mask.width(),
                actual_height: mask.height(),
            });
        }
        for (&m, &t) in mask.words().iter().zip(truth.words()) {
            self.true_positive += u64::from((m & t).count_ones());
            self.false_positive += u64::from((m & !t).count_ones());
            self.false_negative += u64::from((!m & t).count_ones());
        }
        Ok(())
    }

    /// Adds another set of counts.
    pub fn merge(&mut self, other: &QualityCounts) {
        self.true_positive += other.true_positive;
        self.false_positive += other.false_positive;
        self.false_negative += other.false_negative;
    }

    /// The scores of these counts.
    pub fn quality(&self) -> Quality {
        let ratio = |num: u64, den: u64| if den == 0 { 1.0 } else { num as f64 / den as f64 };
        let precision = ratio(self.true_positive, self.true_positive + self.false_positive);
        let recall = ratio(self.true_positive, self.true_positive + self.false_negative);
        let f = if precision + recall > 0.0 { 2.0 * precision * recall / (precision + recall) } else { 0.0 };
        Quality { precision, recall, f }
    }
}

/// Scores one mask against its truth.
pub fn quality(mask: &Mask, truth: &Mask) -> Result<Quality, SilhouetteError> {
    let mut counts = QualityCounts::default();
    counts.add(mask, truth)?;
    Ok(counts.quality())
}

/// One camera's scores over a sequence.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraQuality {
    /// Camera name (`cam00` …).
    pub name: String,
    /// Pooled precision.
    pub precision: f64,
    /// Pooled recall.
    pub recall: f64,
    /// Pooled F-measure.
    pub f: f64,
}

/// Scores per camera and overall: serializes to `{"cameras":[{"name","precision","recall","f"}],"f"}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QualityReport {
    /// Per camera, in rig order.
    pub cameras: Vec<CameraQuality>,
    /// F-measure of the counts pooled over all cameras and frames.
    pub f: f64,
}

impl QualityReport {
    /// A report from per-camera counts and names.
    pub fn from_counts(names: &[String], counts: &[QualityCounts]) -> Result<Self, SilhouetteError> {
        if names.len() != counts.len() {
            return Err(SilhouetteError::CameraCount {
                what: "names",
                expected: counts.len(),
                actual: names.len(),
            });
        }
        let mut total = QualityCounts::default();
        let cameras = names
            .iter()
            .zip(counts)
            .map(|(name, c)| {
                total.merge(c);
                let q = c.quality();
                CameraQuality { name: name.clone(), precision: q.precision, recall: q.recall, f: q.f }
            })
            .collect();
        Ok(Self { cameras, f: total.quality().f })
    }

    /// The JSON form.
    pub fn to_json(&self) -> String {
        // Serializing plain numbers and strings cannot fail.
        serde_json::to_string(self).unwrap_or_default()
    }
}

/// Per-camera accumulation over a sequence (`cam00`, `cam01`, … by default).
#[derive(Debug, Clone, Default)]
pub struct QualityAccumulator {
    /// Camera names.
    pub names: Vec<String>,
    /// Counts per camera.
    pub counts: Vec<QualityCounts>,
}

impl QualityAccumulator {
    /// An accumulator for `cameras` cameras named `camNN`.
    pub fn new(cameras: usize) -> Self {
        Self {
            names: (0..cameras).map(|i| format!("cam{i:02}")).collect(),
            counts: vec![QualityCounts::default(); cameras],
        }
    }

    /// Adds one frame set's masks and truths.
    pub fn add(&mut self, masks: &[Mask], truths: &[Mask]) -> Result<(), SilhouetteError> {
        for (what, n) in [("masks", masks.len()), ("truths", truths.len())] {
            if n != self.counts.len() {
                return Err(SilhouetteError::CameraCount { what, expected: self.counts.len(), actual: n });
            }
        }
        for ((c, m), t) in self.counts.iter_mut().zip(masks).zip(truths) {
            c.add(m, t)?;
        }
        Ok(())
    }

    /// The report.
    pub fn report(&self) -> Result<QualityReport, SilhouetteError> {
        QualityReport::from_counts(&self.names, &self.counts)
    }
}
