//! The design file: one typed, versioned JSON record of a design, written and read by the CLI
//! (`optimize --out`, `shapes sample`, `refine`'s rounds), the page (its "Save design") and the
//! data set's designs folder. Every field a tool adds is a field here, so a renamed one is a
//! compile error and not a silent `None`; fields this version does not know (a newer tool's)
//! are kept as they are and written back.

use glidewright_hull::{check_params, DesignError, LAYOUT_VERSION};
use serde::{Deserialize, Serialize};

use crate::{Objective, OptimizeOptions};

/// A design as stored on disk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DesignRecord {
    /// Design-vector layout version (see `glidewright_hull::cage`).
    pub version: u32,
    /// The design vector.
    pub params: Vec<f64>,
    /// Optional label.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The angle of attack it was designed for (deg).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aoa_deg: Option<f64>,
    /// Weights over the base shapes whose blend it is (a hull sample, a projection).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hull_weights: Option<Vec<f64>>,
    /// The surrogate's coefficients at `aoa_deg`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub predicted: Option<Predicted>,
    /// The model that predicted them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelStamp>,
    /// The optimisation that found it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimizer: Option<OptimizerStamp>,
    /// Where it came from (`sample`, `morph`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Fields of other tools, kept as they are.
    #[serde(flatten)]
    pub other: serde_json::Map<String, serde_json::Value>,
}

/// The surrogate's prediction for a design at its angle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Predicted {
    /// Drag coefficient (ensemble mean).
    pub cd: f64,
    /// Lift coefficient.
    pub cl: f64,
    /// Pitching-moment coefficient.
    pub cm: f64,
    /// Lift over drag.
    pub ld: f64,
    /// The ensemble's standard deviation of L/D.
    pub ld_std: f64,
    /// Whether the ensemble agrees there (see `glidewright_surrogate::Prediction`).
    pub confident: bool,
}

impl From<&glidewright_surrogate::Prediction> for Predicted {
    fn from(p: &glidewright_surrogate::Prediction) -> Predicted {
        Predicted { cd: p.cd, cl: p.cl, cm: p.cm, ld: p.ld, ld_std: p.ld_std, confident: p.ensemble_agrees() }
    }
}

/// Which model made a prediction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelStamp {
    /// FNV-1a 64 of its weights file (hex).
    pub weights_fnv64: String,
    /// FNV-1a 64 of the data set it trained on.
    pub dataset_fnv64: Option<String>,
    /// What each ensemble member trained on, when not all the rows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub members_resample: Option<String>,
}

/// The optimisation that found a design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OptimizerStamp {
    /// What it maximised.
    pub objective: Objective,
    /// Its settings.
    pub options: OptimizeOptions,
    /// Surrogate evaluations it spent.
    pub evals: usize,
}

/// Why a design file was refused.
#[derive(Debug, thiserror::Error)]
pub enum DesignFileError {
    /// Not JSON, or missing `version` / `params`, or a field of the wrong type.
    #[error("not a design file: {0}")]
    Json(#[from] serde_json::Error),
    /// Parsed, but the design is unusable.
    #[error(transparent)]
    Design(#[from] DesignError),
}

impl DesignRecord {
    /// A record of `params` in the current layout, nothing else known.
    pub fn new(params: Vec<f64>) -> DesignRecord {
        DesignRecord {
            version: LAYOUT_VERSION,
            params,
            name: None,
            aoa_deg: None,
            hull_weights: None,
            predicted: None,
            model: None,
            optimizer: None,
            source: None,
            other: Default::default(),
        }
    }

    /// Parses and checks version and parameters (not the mesh).
    pub fn from_json(text: &str) -> Result<DesignRecord, DesignFileError> {
        let d: DesignRecord = serde_json::from_str(text)?;
        if d.version != LAYOUT_VERSION {
            return Err(DesignError::Version(d.version).into());
        }
        check_params(&d.params)?;
        Ok(d)
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("design files serialise")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_refusals() {
        let mut d = DesignRecord::new(vec![0.01; glidewright_hull::PARAMS]);
        d.aoa_deg = Some(9.0);
        d.predicted = Some(Predicted { cd: 0.1, cl: 0.6, cm: 0.01, ld: 6.0, ld_std: 0.2, confident: true });
        d.optimizer =
            Some(OptimizerStamp { objective: Objective::Aoa(9.0), options: OptimizeOptions::default(), evals: 100 });
        d.other.insert("a_newer_tools_field".into(), serde_json::json!({"kept": [1, 2]}));
        let back = DesignRecord::from_json(&d.to_json()).unwrap();
        assert_eq!(back, d);
        assert!(DesignRecord::from_json("{").unwrap_err().to_string().starts_with("not a design file"));
        let e = DesignRecord::from_json(r#"{"version": 99, "params": []}"#).unwrap_err();
        assert!(e.to_string().contains("layout version 99"), "{e}");
        let e = DesignRecord::from_json(r#"{"version": 1, "params": [1, 2]}"#).unwrap_err();
        assert!(e.to_string().contains("has 2 entries"), "{e}");
    }

    #[test]
    fn a_known_field_of_the_wrong_type_is_refused_not_dropped() {
        let params = serde_json::to_string(&vec![0.0; glidewright_hull::PARAMS]).unwrap();
        let text = format!(r#"{{"version": 1, "params": {params}, "aoa_deg": "nine"}}"#);
        let e = DesignRecord::from_json(&text).unwrap_err();
        assert!(e.to_string().contains("not a design file"), "{e}");
    }

    #[test]
    fn reads_every_design_file_the_loop_wrote() {
        // The rounds' optima, as `optimize --out` wrote them before the record was typed: each
        // parses, and no field of theirs is left untyped.
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/dataset/designs");
        let mut read = 0;
        for round in std::fs::read_dir(&root).unwrap() {
            for file in std::fs::read_dir(round.unwrap().path()).unwrap() {
                let path = file.unwrap().path();
                let d = DesignRecord::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
                assert!(d.aoa_deg.is_some() && d.predicted.is_some() && d.optimizer.is_some(), "{}", path.display());
                assert!(d.model.is_some_and(|m| m.weights_fnv64.len() == 16), "{}", path.display());
                assert!(d.other.is_empty(), "{}: untyped fields {:?}", path.display(), d.other.keys());
                read += 1;
            }
        }
        assert!(read >= 100, "only {read} design files");
    }
}
