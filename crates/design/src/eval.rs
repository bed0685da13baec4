//! One question to the model and its answer, as `glidewright eval` reads them from a stream of
//! JSON lines and prints them: a design vector and an angle in, the coefficients out, with
//! whether the hull is valid and whether the model covers the question at all.

use glidewright_hull::{FeatureSpace, ShapeSpace, FEATURES};
use glidewright_surrogate::{Surrogate, SurrogateError, AOA_RANGE_DEG};
use serde::{Deserialize, Serialize};

/// A line of the stream: `{"params": [...], "aoa_deg": 4.0}`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct EvalQuery {
    /// The design vector.
    pub params: Vec<f64>,
    /// The angle of attack (deg).
    pub aoa_deg: f64,
}

/// Why a line has no answer.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The bytes are not UTF-8.
    #[error("not UTF-8 text: {0}")]
    NotUtf8(#[from] std::str::Utf8Error),
    /// The text is not JSON.
    #[error("not JSON: {0}")]
    NotJson(serde_json::Error),
    /// `params` is missing or not a list of numbers.
    #[error("`params` must be an array of numbers: {0}")]
    Params(serde_json::Error),
    /// `aoa_deg` is missing or not a number.
    #[error("`aoa_deg` must be a number")]
    Aoa,
    /// The model refused the question (a design vector of the wrong length, say).
    #[error(transparent)]
    Predict(#[from] SurrogateError),
}

impl EvalQuery {
    /// Reads one line (without its newline). Each field is read on its own so that the error
    /// names the one that is wrong.
    pub fn parse(line: &[u8]) -> Result<EvalQuery, EvalError> {
        let text = std::str::from_utf8(line)?;
        let value: serde_json::Value = serde_json::from_str(text).map_err(EvalError::NotJson)?;
        let params =
            serde_json::from_value(value.get("params").cloned().unwrap_or_default()).map_err(EvalError::Params)?;
        let aoa_deg = value.get("aoa_deg").and_then(serde_json::Value::as_f64).ok_or(EvalError::Aoa)?;
        Ok(EvalQuery { params, aoa_deg })
    }
}

/// The answer to a query. Fields in alphabetical order: the order the stream has always had.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalAnswer {
    /// The angles the model covers (deg), `[lo, hi]`.
    pub aoa_range_deg: [f64; 2],
    /// Drag coefficient (ensemble mean).
    pub cd: f64,
    /// Lift coefficient.
    pub cl: f64,
    /// Pitching-moment coefficient.
    pub cm: f64,
    /// The hull's shape features (`--hull-features`); `None` inside means no positive volume.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hull_features: Option<Option<[f64; FEATURES]>>,
    /// Whether the model covers the question: a valid hull at an angle the data set has
    /// ([`covers`]). Where it does not, the numbers are an extrapolation.
    pub in_range: bool,
    /// Lift over drag.
    pub ld: f64,
    /// The ensemble's standard deviation of L/D.
    pub uncertainty: f64,
    /// Whether the hull is valid geometry (closed, positive volume, not self-intersecting).
    pub valid: bool,
}

/// Whether the model covers a question about a hull at `aoa_deg`: the hull valid, the angle
/// within [`AOA_RANGE_DEG`]. The one rule `eval` and the page both answer by.
pub fn covers(valid: bool, aoa_deg: f64) -> bool {
    let (lo, hi) = AOA_RANGE_DEG;
    valid && (lo..=hi).contains(&aoa_deg)
}

/// Answers queries, reusing its meshes between them.
#[derive(Debug)]
pub struct Evaluator {
    space: ShapeSpace,
    features: Option<FeatureSpace>,
    scratch: Vec<f32>,
}

impl Evaluator {
    /// An evaluator on the designer's shape space; with `hull_features`, each answer carries
    /// the hull's shape features.
    pub fn new(hull_features: bool) -> Evaluator {
        Evaluator {
            space: ShapeSpace::default(),
            features: hull_features.then(FeatureSpace::default),
            scratch: Vec::new(),
        }
    }

    /// The answer to one line of the stream.
    pub fn answer_line(&mut self, surrogate: &Surrogate, line: &[u8]) -> Result<EvalAnswer, EvalError> {
        let query = EvalQuery::parse(line)?;
        self.answer(surrogate, &query)
    }

    /// The answer to `query`.
    pub fn answer(&mut self, surrogate: &Surrogate, query: &EvalQuery) -> Result<EvalAnswer, EvalError> {
        let p = surrogate.predict(&[(&query.params, query.aoa_deg)])?[0];
        let valid = self.space.deform(&query.params).is_ok();
        let hull_features = self.features.as_ref().map(|f| {
            let mut out = Vec::new();
            f.features_of(&[(&query.params, query.aoa_deg)], &mut self.scratch, &mut out);
            out[0].map(|f| f.map(f64::from))
        });
        let (lo, hi) = AOA_RANGE_DEG;
        Ok(EvalAnswer {
            aoa_range_deg: [lo, hi],
            cd: p.cd,
            cl: p.cl,
            cm: p.cm,
            hull_features,
            in_range: covers(valid, query.aoa_deg),
            ld: p.ld,
            uncertainty: p.ld_std,
            valid,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_bad_field_is_named() {
        let err = |line: &[u8]| EvalQuery::parse(line).unwrap_err().to_string();
        assert!(err(b"\xff").starts_with("not UTF-8 text"));
        assert!(err(b"{").starts_with("not JSON"));
        assert!(err(br#"{"aoa_deg": 1}"#).starts_with("`params` must be an array of numbers"));
        assert!(err(br#"{"params": ["x"], "aoa_deg": 1}"#).starts_with("`params` must be"));
        assert_eq!(err(br#"{"params": [0.0]}"#), "`aoa_deg` must be a number");
        assert_eq!(
            EvalQuery::parse(br#"{"params": [0.5, -1], "aoa_deg": 4}"#).unwrap(),
            EvalQuery { params: vec![0.5, -1.0], aoa_deg: 4.0 }
        );
    }

    #[test]
    fn the_model_covers_valid_hulls_inside_the_trained_angles() {
        assert!(covers(true, 0.0) && covers(true, AOA_RANGE_DEG.1));
        assert!(!covers(false, 0.0), "an invalid hull is outside whatever the angle");
        assert!(!covers(true, 1e308) && !covers(true, f64::NAN) && !covers(true, AOA_RANGE_DEG.0 - 0.1));
    }
}
