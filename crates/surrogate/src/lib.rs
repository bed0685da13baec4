//! The neural fluid surrogate: (design vector, angle of attack) -> (Cd, Cl, Cm) in microseconds,
//! standing in for minutes of OpenFOAM (the paper's second contribution).
//!
//! Owns the model files (`models/surrogate.safetensors` + `models/surrogate.json`), batched
//! inference, the gradient of L/D with respect to the design vector and the angle (candle's
//! autodiff), and the ensemble spread that flags extrapolation. Each member is the paper's
//! 4-layer MLP (three hidden layers with batch normalisation and tanh, one linear output layer);
//! batch norm is folded into the linear layers when a model is saved, so inference is
//! `tanh(W x + b)` three times and one `W x + b`. Training lives behind the native-only
//! `train` feature ([`train`]).
//!
//! **Invariant:** builds for wasm32 (candle-core without default features, no IO, no threads);
//! the browser and the CLI load exactly the same two files through [`Surrogate::from_bytes`].
//! Depends on the hull crate only for the design-vector layout.

#[cfg(feature = "train")]
pub mod train;

use candle_core::{DType, Device, Tensor, Var};
use glidewright_hull::{LAYOUT_VERSION, PARAMS};
use serde::{Deserialize, Serialize};

/// Network inputs: the design vector and the angle of attack (deg).
pub const INPUTS: usize = PARAMS + 1;
/// Network outputs, in order.
pub const OUTPUTS: [&str; 3] = ["cd", "cl", "cm"];
/// Format tag of `surrogate.json`.
pub const FORMAT: &str = "glidewright-surrogate/1";

/// `surrogate.json`: everything needed to use the weights, and where they came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metadata {
    /// Always [`FORMAT`].
    pub format: String,
    /// Design-vector layout the inputs follow.
    pub layout_version: u32,
    /// Hidden-layer widths (three for the paper's 4-layer MLP).
    pub hidden: Vec<usize>,
    /// Hidden activation.
    pub activation: String,
    /// Ensemble members.
    pub members: usize,
    /// Input normalisation: x' = (x - mean) / std.
    pub input_mean: Vec<f64>,
    /// See `input_mean`.
    pub input_std: Vec<f64>,
    /// Output normalisation: y = y' * std + mean, per output (Cd, Cl, Cm).
    pub output_mean: Vec<f64>,
    /// See `output_mean`.
    pub output_std: Vec<f64>,
    /// Smallest value of each output in the training rows (empty in files from before it).
    #[serde(default)]
    pub output_min: Vec<f64>,
    /// Largest value of each output in the training rows.
    #[serde(default)]
    pub output_max: Vec<f64>,
    /// Training settings, data-set hash, held-out shapes and metrics (free-form, from `train`).
    pub training: serde_json::Value,
    /// Shape ids held out of training (the test split).
    pub test_shapes: Vec<String>,
    /// FNV-1a 64 of the safetensors file, hex: a corrupted weights file is refused.
    pub weights_fnv64: String,
}

/// Why a model cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SurrogateError {
    /// `surrogate.json` is not valid.
    #[error("surrogate.json: {0}")]
    Metadata(String),
    /// The model was trained on another design-vector layout.
    #[error("the surrogate was trained on design layout {0}; this build uses layout {LAYOUT_VERSION}")]
    Layout(u32),
    /// The weights file does not match its metadata (corrupted or from another model).
    #[error("surrogate.safetensors: {0}")]
    Weights(String),
    /// An input is not usable.
    #[error("input {index}: {reason}")]
    Input {
        /// Position in the batch.
        index: usize,
        /// Why.
        reason: String,
    },
    /// candle failed.
    #[error("tensor: {0}")]
    Tensor(#[from] candle_core::Error),
}

/// FNV-1a, 64 bit: a checksum for corruption, not for security.
pub fn fnv64(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// One folded layer: y = x W^T + b.
#[derive(Clone, Debug)]
struct Layer {
    w: Tensor,
    b: Tensor,
}

/// One prediction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// Ensemble means.
    pub cd: f64,
    /// See `cd`.
    pub cl: f64,
    /// See `cd`.
    pub cm: f64,
    /// Lift-to-drag ratio of the ensemble means, `cl / cd`: a member that puts Cd near zero
    /// cannot blow it up (it shows in `ld_std` instead).
    pub ld: f64,
    /// Spread (standard deviation) of L/D over the members: large where the model extrapolates.
    pub ld_std: f64,
    /// Spread of Cd over the members.
    pub cd_std: f64,
    /// Spread of Cl over the members.
    pub cl_std: f64,
}

/// A loaded ensemble.
#[derive(Clone, Debug)]
pub struct Surrogate {
    /// Its metadata.
    pub meta: Metadata,
    members: Vec<Vec<Layer>>,
    input_mean: Tensor,
    input_std: Tensor,
    output_mean: Tensor,
    output_std: Tensor,
}

fn tensor_name(member: usize, layer: usize, what: &str) -> String {
    format!("member{member}.layer{layer}.{what}")
}

impl Surrogate {
    /// Loads `surrogate.json` and `surrogate.safetensors` (as text and bytes: no IO here).
    pub fn from_bytes(json: &str, safetensors: &[u8]) -> Result<Surrogate, SurrogateError> {
        let meta: Metadata = serde_json::from_str(json).map_err(|e| SurrogateError::Metadata(e.to_string()))?;
        if meta.format != FORMAT {
            return Err(SurrogateError::Metadata(format!("format '{}', expected '{FORMAT}'", meta.format)));
        }
        if meta.layout_version != LAYOUT_VERSION {
            return Err(SurrogateError::Layout(meta.layout_version));
        }
        let sizes_ok = meta.input_mean.len() == INPUTS
            && meta.input_std.len() == INPUTS
            && meta.output_mean.len() == OUTPUTS.len()
            && meta.output_std.len() == OUTPUTS.len()
            && meta.members > 0
            && !meta.hidden.is_empty();
        if !sizes_ok {
            return Err(SurrogateError::Metadata("normalisation or architecture sizes do not match the inputs".into()));
        }
        if meta.activation != "tanh" {
            return Err(SurrogateError::Metadata(format!("activation '{}' is not supported", meta.activation)));
        }
        if fnv64(safetensors) != meta.weights_fnv64 {
            return Err(SurrogateError::Weights(
                "checksum differs from surrogate.json (corrupted, or the two files are from different models)".into(),
            ));
        }
        let tensors = candle_core::safetensors::load_buffer(safetensors, &Device::Cpu)
            .map_err(|e| SurrogateError::Weights(e.to_string()))?;
        let widths: Vec<usize> = std::iter::once(INPUTS).chain(meta.hidden.iter().copied()).chain([OUTPUTS.len()]).collect();
        let mut members = Vec::new();
        for m in 0..meta.members {
            let mut layers = Vec::new();
            for (l, pair) in widths.windows(2).enumerate() {
                let get = |what: &str, shape: &[usize]| -> Result<Tensor, SurrogateError> {
                    let name = tensor_name(m, l, what);
                    let t = tensors.get(&name).ok_or_else(|| SurrogateError::Weights(format!("no tensor {name}")))?;
                    if t.dims() != shape {
                        return Err(SurrogateError::Weights(format!("{name} has shape {:?}, expected {shape:?}", t.dims())));
                    }
                    let t = t.to_dtype(DType::F32)?;
                    let finite = t.flatten_all()?.to_vec1::<f32>()?.iter().all(|v| v.is_finite());
                    if !finite {
                        return Err(SurrogateError::Weights(format!("{name} holds non-finite values")));
                    }
                    Ok(t)
                };
                layers.push(Layer {
                    w: get("weight", &[pair[1], pair[0]])?,
                    b: get("bias", &[pair[1]])?,
                });
            }
            members.push(layers);
        }
        let row = |v: &[f64]| Tensor::from_vec(v.iter().map(|&x| x as f32).collect::<Vec<_>>(), (1, v.len()), &Device::Cpu);
        if meta.input_std.iter().chain(&meta.output_std).any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(SurrogateError::Metadata("a normalisation spread is not positive".into()));
        }
        Ok(Surrogate {
            input_mean: row(&meta.input_mean)?,
            input_std: row(&meta.input_std)?,
            output_mean: row(&meta.output_mean)?,
            output_std: row(&meta.output_std)?,
            members,
            meta,
        })
    }

    /// Raw inputs (n x INPUTS) -> each member's denormalised outputs (n x 3).
    fn forward(&self, x: &Tensor) -> Result<Vec<Tensor>, SurrogateError> {
        let z = x.broadcast_sub(&self.input_mean)?.broadcast_div(&self.input_std)?;
        let mut out = Vec::with_capacity(self.members.len());
        for layers in &self.members {
            let mut h = z.clone();
            for (i, l) in layers.iter().enumerate() {
                h = h.matmul(&l.w.t()?)?.broadcast_add(&l.b)?;
                if i + 1 < layers.len() {
                    h = h.tanh()?;
                }
            }
            out.push(h.broadcast_mul(&self.output_std)?.broadcast_add(&self.output_mean)?);
        }
        Ok(out)
    }

    fn input_tensor(batch: &[(&[f64], f64)]) -> Result<Tensor, SurrogateError> {
        let mut data = Vec::with_capacity(batch.len() * INPUTS);
        for (index, (params, aoa)) in batch.iter().enumerate() {
            if params.len() != PARAMS {
                return Err(SurrogateError::Input {
                    index,
                    reason: format!("design vector has {} entries, layout {LAYOUT_VERSION} has {PARAMS}", params.len()),
                });
            }
            if !(aoa.is_finite() && params.iter().all(|p| p.is_finite())) {
                return Err(SurrogateError::Input {
                    index,
                    reason: "not a finite number".into(),
                });
            }
            data.extend(params.iter().map(|&p| p as f32));
            data.push(*aoa as f32);
        }
        Ok(Tensor::from_vec(data, (batch.len(), INPUTS), &Device::Cpu)?)
    }

    /// A cautious L/D for prediction `p`: lift shrunk toward zero and drag grown, each by
    /// `caution` standard deviations of the members, and drag held at least at the smallest
    /// Cd the model was trained on (no lower drag was ever measured), so a design only the
    /// model's extrapolation makes good scores low and an optimiser maximising this stays
    /// where the data is. NaN where the mean drag is not positive: no hull has that.
    pub fn cautious_ld(&self, p: &Prediction, caution: f64) -> f64 {
        if !(p.cd > 0.0) {
            return f64::NAN;
        }
        let floor = self.meta.output_min.first().copied().unwrap_or(0.0);
        let cd = (p.cd + caution * p.cd_std).max(floor);
        let cl = p.cl.signum() * (p.cl.abs() - caution * p.cl_std).max(0.0);
        cl / cd
    }

    /// Predictions for a batch of (design vector, AoA in degrees).
    pub fn predict(&self, batch: &[(&[f64], f64)]) -> Result<Vec<Prediction>, SurrogateError> {
        if batch.is_empty() {
            return Ok(Vec::new());
        }
        let x = Self::input_tensor(batch)?;
        let outs: Vec<Vec<Vec<f32>>> = self.forward(&x)?.iter().map(|t| t.to_vec2::<f32>()).collect::<Result<_, _>>()?;
        let m = outs.len() as f64;
        Ok((0..batch.len())
            .map(|i| {
                let mean = |k: usize| outs.iter().map(|o| o[i][k] as f64).sum::<f64>() / m;
                let std = |k: usize| (outs.iter().map(|o| (o[i][k] as f64 - mean(k)).powi(2)).sum::<f64>() / m).sqrt();
                let lds: Vec<f64> = outs.iter().map(|o| o[i][1] as f64 / o[i][0] as f64).collect();
                let ld = mean(1) / mean(0);
                let ld_std = (lds.iter().map(|v| (v - ld).powi(2)).sum::<f64>() / m).sqrt();
                Prediction {
                    cd: mean(0),
                    cl: mean(1),
                    cm: mean(2),
                    ld,
                    ld_std,
                    cd_std: std(0),
                    cl_std: std(1),
                }
            })
            .collect())
    }

    /// L/D (as [`Prediction::ld`]: ratio of the ensemble means) and its gradient with respect
    /// to the design vector and the AoA (deg).
    pub fn ld_gradient(&self, params: &[f64], aoa_deg: f64) -> Result<(f64, Vec<f64>, f64), SurrogateError> {
        let x = Var::from_tensor(&Self::input_tensor(&[(params, aoa_deg)])?)?;
        let outs = self.forward(x.as_tensor())?;
        let mut total: Option<Tensor> = None;
        for o in &outs {
            total = Some(match total {
                None => o.clone(),
                Some(t) => t.add(o)?,
            });
        }
        // The members' sum: its Cl / Cd is the ratio of the means.
        let total = total.expect("at least one member");
        let mean = total.narrow(1, 1, 1)?.div(&total.narrow(1, 0, 1)?)?;
        let grads = mean.backward()?;
        let g = grads
            .get(x.as_tensor())
            .ok_or_else(|| SurrogateError::Metadata("no gradient reached the inputs".into()))?
            .flatten_all()?
            .to_vec1::<f32>()?;
        let ld = mean.flatten_all()?.to_vec1::<f32>()?[0] as f64;
        Ok((ld, g[..PARAMS].iter().map(|&v| v as f64).collect(), g[PARAMS] as f64))
    }
}
