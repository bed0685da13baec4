//! The design file: a versioned JSON document carrying a design vector. Later layers (AoA,
//! predicted coefficients, the model it came from) add fields; unknown fields are kept.

use serde::{Deserialize, Serialize};

use crate::cage::LAYOUT_VERSION;
use crate::space::{check_params, DesignError};

/// A design as stored on disk and in links.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DesignFile {
    /// Design-vector layout version (see [`crate::cage`]).
    pub version: u32,
    /// The design vector.
    pub params: Vec<f64>,
    /// Optional label.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Fields added by other tools, kept as they are.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// Why a design file was refused.
#[derive(Debug, thiserror::Error)]
pub enum DesignFileError {
    /// Not JSON, or missing `version` / `params`.
    #[error("not a design file: {0}")]
    Json(#[from] serde_json::Error),
    /// Parsed, but the design is unusable.
    #[error(transparent)]
    Design(#[from] DesignError),
}

impl DesignFile {
    /// A design file for `params` in the current layout.
    pub fn new(params: Vec<f64>) -> DesignFile {
        DesignFile {
            version: LAYOUT_VERSION,
            params,
            name: None,
            extra: Default::default(),
        }
    }

    /// Parses and checks version and parameters (not the mesh).
    pub fn from_json(text: &str) -> Result<DesignFile, DesignFileError> {
        let d: DesignFile = serde_json::from_str(text)?;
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
        let mut d = DesignFile::new(vec![0.01; crate::PARAMS]);
        d.extra.insert("aoa_deg".into(), 9.0.into());
        let back = DesignFile::from_json(&d.to_json()).unwrap();
        assert_eq!(back, d);
        assert!(DesignFile::from_json("{").unwrap_err().to_string().starts_with("not a design file"));
        let e = DesignFile::from_json(r#"{"version": 99, "params": []}"#).unwrap_err();
        assert!(e.to_string().contains("layout version 99"), "{e}");
        let e = DesignFile::from_json(r#"{"version": 1, "params": [1, 2]}"#).unwrap_err();
        assert!(e.to_string().contains("has 2 entries"), "{e}");
    }
}
