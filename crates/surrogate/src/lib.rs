//! The neural fluid surrogate: (design vector, angle of attack) -> (Cd, Cl, Cm) in microseconds,
//! standing in for minutes of OpenFOAM (the paper's second contribution).
//!
//! Owns the model files (`models/surrogate.safetensors` + `models/surrogate.json`), batched
//! inference, the gradient of L/D with respect to the design vector and the angle (candle's
//! autodiff), and the ensemble spread that flags where a prediction may be far off (its scale
//! calibrated in training on held-out rows: [`FlagCalibration`]). Each member is the paper's
//! 4-layer MLP (three hidden layers with batch normalisation and tanh, one linear output layer);
//! batch norm is folded into the linear layers when a model is saved, so inference is
//! `tanh(W x + b)` three times and one `W x + b`. Training lives behind the native-only
//! `train` feature ([`train`]).
//!
//! **Two forward passes.** [`Surrogate::predict`] (the optimiser, the CLI's `eval`, the
//! browser) runs a fused f32 kernel (module `fused`): at load the weights are copied into
//! plain `Vec<f32>`s packed for it, and a call runs every member over blocks of rows with two
//! scratch buffers, no tensors and no allocation per layer. candle's tensors stay where autodiff
//! or training needs them: [`Surrogate::ld_gradient`], [`train`], and
//! [`Surrogate::predict_candle`], the per-op path `predict` used to be, kept as the reference
//! the kernel is tested and benchmarked against. At these sizes (96 -> 64 -> 64 -> 64 -> 3)
//! candle spends its time allocating and dispatching per op, not multiplying: natively the
//! kernel is ~6x faster at batch 1 and ~10x at batch 12 and 64 (benches/inference.rs prints
//! the figures and ratios).
//!
//! **Why hand-written.** The kernel is a register tile (4 rows x 16 outputs natively, 2 rows
//! in wasm32) written as plain
//! loops over fixed-size arrays, which LLVM vectorises for x86-64 and for wasm32 with simd128,
//! with bias and tanh applied to the tile in registers, so a layer is one pass; tanh is a
//! branch-free rational approximation (within 5-7 ulp), since a libm call per element costs
//! more than the products. The one `unsafe` is the x86-64 run-time switch to the same code
//! compiled with AVX2+FMA or AVX-512 (after `is_x86_feature_detected!`). The GEMM crates (`gemm`, candle's own, and
//! `matrixmultiply`; both have simd128 kernels) take raw pointers (`unsafe` at every call) and
//! leave bias and tanh to separate sweeps; the benchmark times `gemm` doing only a forward
//! pass's products, which natively runs at about the fused pass's whole rate (within ~25%
//! either way): no clear win to pay the unsafe calls and extra passes for. A complete
//! gemm-based pass, and either crate in wasm, were not measured.
//!
//! **Numerics.** The fused pass rounds differently from candle's (sum order, FMA, tanh): Cd,
//! Cl, Cm and their spreads agree to <1e-6 of max(1, |v|) (~3e-7 typical), each member output
//! is as close to an f64 evaluation as candle's own f32 pass; L/D and its spread, ratios, agree
//! to what 1e-6 in Cl and Cd makes divided by Cd (tests/fused.rs, the unit tests).
//!
//! **Inputs.** The design vector and the angle, and optionally the hull's shape features
//! ([`Metadata::input_features`]): a model that lists them measures them itself, from the design
//! vector, in `glidewright_hull::FeatureSpace` (the same code in training, native and wasm), so
//! every caller still passes (design vector, AoA). Measured in `docs/data/recipe.md`.
//!
//! **Invariant:** builds for wasm32 (candle-core without default features, no IO, no threads);
//! the browser and the CLI load exactly the same two files through [`Surrogate::from_bytes`].
//! Depends on the hull crate for the design-vector layout, the hull features and the base
//! shapes' span (the fused kernel's fold, `fused.rs`).

mod fused;
pub mod lanes;
#[cfg(feature = "train")]
pub mod recipe;
#[cfg(feature = "train")]
pub mod train;

use candle_core::{DType, Device, Tensor, Var};
use glidewright_hull::{FeatureSpace, FEATURES, FEATURE_NAMES, LAYOUT_VERSION, PARAMS};
use serde::{Deserialize, Serialize};

/// Network inputs: the design vector and the angle of attack (deg).
pub const INPUTS: usize = PARAMS + 1;
/// Network outputs, in order.
pub const OUTPUTS: [&str; 3] = ["cd", "cl", "cm"];
/// Format tag of `surrogate.json`.
pub const FORMAT: &str = "glidewright-surrogate/1";

/// The angles of attack (deg) the data set covers and a model learns from (`cfd manifest`'s
/// -30 to 30): outside them a prediction is an extrapolation, whatever the hull.
pub const AOA_RANGE_DEG: (f64, f64) = (-30.0, 30.0);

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
    /// Per output, whether the network predicts its natural logarithm (the denormalised output
    /// is then exponentiated, in every member before the ensemble statistics). Drag is positive
    /// and spans 20x over the data set, so learning ln Cd weighs relative errors alike and can
    /// never predict zero or negative drag. Empty in files from before it: none.
    #[serde(default)]
    pub output_log: Vec<bool>,
    /// Names of the inputs after the design vector and the angle: the hull's shape features
    /// ([`glidewright_hull::FEATURE_NAMES`], computed by the model itself from the design vector
    /// in [`glidewright_hull::FeatureSpace`]), or none. Empty in files from before them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub input_features: Vec<String>,
    /// Converged data-set rows the model saw, its lockbox's included (0 in files from before
    /// it): `glidewright train --if-grown` retrains once the data set outgrows this.
    #[serde(default)]
    pub dataset_rows: usize,
    /// How it was trained: the recipe, the data it saw and its lockbox scores.
    pub training: Training,
    /// Shape ids held out of training: the lockbox (`train::lockbox_shapes` at training time).
    pub test_shapes: Vec<String>,
    /// FNV-1a 64 of the safetensors file, hex: a corrupted weights file is refused.
    pub weights_fnv64: String,
    /// How the "ensemble disagrees" flag was calibrated, and how well it marks the rows where
    /// the model is far off. None in files from before it: the flag's scale is then 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flag: Option<FlagCalibration>,
}

/// A prediction is "far off" where its L/D misses CFD's by more than this share of |L/D| (of 1
/// near zero): the error the flag is meant to warn of.
pub const FAR_OFF: f64 = 0.1;

/// A tenth of |L/D|, of 1 near zero: the band of [`FAR_OFF`] around an L/D.
fn ld_band(ld: f64) -> f64 {
    FAR_OFF * ld.abs().max(1.0)
}

/// Whether a predicted L/D is far off CFD's ([`FAR_OFF`]); a NaN prediction is.
pub fn far_off(predicted_ld: f64, cfd_ld: f64) -> bool {
    let miss = (predicted_ld - cfd_ld).abs();
    miss.is_nan() || miss > ld_band(cfd_ld)
}

/// How the flag of [`Prediction::ensemble_agrees`] was calibrated: the members' spread is
/// scaled by `spread_scale`, chosen on the cross-validation's held-out rows (shapes the fold's
/// model never saw) as the scale that best separates far-off rows from the rest (the largest
/// F1 of "flagged" against "far off"); the lockbox then scores the shipped model's flag once.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlagCalibration {
    /// A prediction is flagged where `spread_scale * ld_std > 0.1 * max(|ld|, 1)`.
    pub spread_scale: f64,
    /// The flag at that scale on the cross-validation's held-out rows (where it was chosen).
    pub cross_validation: FlagScore,
    /// The shipped model's flag on the lockbox's rows (never trained on, nor chosen on).
    pub lockbox: FlagScore,
    /// The shipped model's flag on the base shapes' rows, which it trained on.
    pub base_shapes: FlagScore,
}

/// How a flag did on some rows: how many were far off ([`FAR_OFF`]), flagged, and both.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FlagScore {
    /// Rows scored.
    pub rows: usize,
    /// Rows whose prediction was far off CFD.
    pub far_off: usize,
    /// Rows flagged.
    pub flagged: usize,
    /// Rows flagged and far off.
    pub flagged_far_off: usize,
}

impl FlagScore {
    /// Scores `rows` of (prediction, CFD L/D) under the flag of `spread_scale`.
    pub fn of(rows: impl IntoIterator<Item = (Prediction, f64)>, spread_scale: f64) -> FlagScore {
        let mut s = FlagScore::default();
        for (p, cfd_ld) in rows {
            let (far, flagged) = (far_off(p.ld, cfd_ld), !p.agrees_at(spread_scale));
            s.rows += 1;
            s.far_off += far as usize;
            s.flagged += flagged as usize;
            s.flagged_far_off += (far && flagged) as usize;
        }
        s
    }

    /// Of the rows flagged, the share far off (1 where none is flagged).
    pub fn precision(&self) -> f64 {
        if self.flagged == 0 {
            1.0
        } else {
            self.flagged_far_off as f64 / self.flagged as f64
        }
    }

    /// Of the rows far off, the share flagged (1 where none is far off).
    pub fn recall(&self) -> f64 {
        if self.far_off == 0 {
            1.0
        } else {
            self.flagged_far_off as f64 / self.far_off as f64
        }
    }

    /// The share of the rows flagged.
    pub fn flagged_share(&self) -> f64 {
        self.flagged as f64 / self.rows.max(1) as f64
    }

    /// F1, the harmonic mean of precision and recall (0 where nothing is flagged right).
    pub fn f1(&self) -> f64 {
        let (p, r) = (self.precision(), self.recall());
        if self.flagged_far_off == 0 {
            0.0
        } else {
            2.0 * p * r / (p + r)
        }
    }
}

/// How a model was trained, as `glidewright train` records it. (Fields in alphabetical order:
/// the order the free-form record before it was written in, so a retrained model's file is
/// byte for byte the one the same data and recipe gave then.)
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Training {
    /// Rows per step.
    pub batch: usize,
    /// FNV-1a 64 (hex) of the data-set bytes it was trained from.
    pub dataset_fnv64: String,
    /// Epochs.
    pub epochs: usize,
    /// Which rows were held out of training.
    pub held_out: String,
    /// The shipped network's scores on the held-out rows (the lockbox).
    pub lockbox: HeldOutScores,
    /// The loss.
    pub loss: String,
    /// Peak learning rate.
    pub lr: f64,
    /// What each member trained on, when not every row (absent: every row).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub members_resample: Option<String>,
    /// The optimiser.
    pub optimizer: String,
    /// What the rows are solutions of (absent in models from before one data set per physics,
    /// all of which were k-omega SST with wall functions at the `fine` level).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub physics: Option<DataPhysics>,
    /// Learning-rate schedule after the warm-up.
    pub schedule: String,
    /// Wall time of the training (s).
    pub seconds: f64,
    /// Seed of the initialisation and the batches.
    pub seed: u64,
    /// Held-out rows.
    pub test_rows: usize,
    /// Rows trained on.
    pub train_rows: usize,
    /// Warm-up epochs.
    pub warmup_epochs: usize,
    /// Adam's decoupled weight decay.
    pub weight_decay: f64,
}

/// R^2 of each coefficient and the L/D error (mean |predicted - CFD L/D| / mean |CFD L/D|)
/// on held-out rows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HeldOutScores {
    /// L/D error (a fraction).
    pub ld_error: f64,
    /// R^2 of Cd.
    pub r2_cd: f64,
    /// R^2 of Cl.
    pub r2_cl: f64,
    /// R^2 of Cm.
    pub r2_cm: f64,
}

/// The physics of a data set's rows, as `cfd.csv` names it: the mesh level and the flow model.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct DataPhysics {
    /// Mesh level (`fine`, `wall`).
    pub mesh_level: String,
    /// Flow model (`kOmegaSST`, `laminar`, `kOmegaSSTLM`).
    pub turbulence: String,
}

/// What a model is trained from: the data set's hash and the physics of its rows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DataSource {
    /// FNV-1a 64 (hex) of the data-set bytes.
    pub fnv64: String,
    /// The rows' physics, if they share one.
    pub physics: Option<DataPhysics>,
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

/// FNV-1a, 64 bit, as hex: a checksum for corruption, not for security.
pub fn fnv64(bytes: &[u8]) -> String {
    format!("{:016x}", fnv1a(bytes))
}

/// FNV-1a, 64 bit.
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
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
    /// Whether the ensemble agrees here: [`Prediction::agrees_at`] the model's calibrated
    /// spread scale ([`FlagCalibration`]).
    pub agrees: bool,
}

impl Prediction {
    /// Whether the ensemble agrees here (its calibrated flag is not raised). The optimiser's
    /// "confident" and the page's badge are this test.
    pub fn ensemble_agrees(&self) -> bool {
        self.agrees
    }

    /// Whether the L/D spread, scaled by `spread_scale`, is at most a tenth of |L/D| (of 1 for
    /// an L/D near zero).
    pub fn agrees_at(&self, spread_scale: f64) -> bool {
        spread_scale * self.ld_std <= ld_band(self.ld)
    }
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
    /// [`Metadata::output_log`], one entry per output.
    output_log: [bool; 3],
    /// The same weights as `members`, packed for the fused kernel behind [`Surrogate::predict`].
    fused: fused::Fused,
    /// Where the hull features of [`Metadata::input_features`] are measured; `None` for a
    /// model of the design vector and angle alone.
    features: Option<FeatureSpace>,
}

/// Ensemble statistics of `rows` predictions from each member's outputs `out(member, row, k)`
/// (k: Cd, Cl, Cm), in f64.
fn summarise(
    members: usize,
    rows: usize,
    spread_scale: f64,
    out: impl Fn(usize, usize, usize) -> f64,
) -> Vec<Prediction> {
    let m = members as f64;
    (0..rows)
        .map(|i| {
            let o = |j: usize, k: usize| out(j, i, k);
            let mean = |k: usize| (0..members).map(|j| o(j, k)).sum::<f64>() / m;
            let (cd, cl, cm) = (mean(0), mean(1), mean(2));
            let std = |k: usize, mu: f64| ((0..members).map(|j| (o(j, k) - mu).powi(2)).sum::<f64>() / m).sqrt();
            let ld = cl / cd;
            let ld_std = ((0..members).map(|j| (o(j, 1) / o(j, 0) - ld).powi(2)).sum::<f64>() / m).sqrt();
            let p = Prediction { cd, cl, cm, ld, ld_std, cd_std: std(0, cd), cl_std: std(1, cl), agrees: false };
            Prediction { agrees: p.agrees_at(spread_scale), ..p }
        })
        .collect()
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
        let features = match meta.input_features.as_slice() {
            [] => None,
            names if names == FEATURE_NAMES => Some(FeatureSpace::default()),
            names => {
                return Err(SurrogateError::Metadata(format!(
                    "input_features {names:?} are not the hull features this build computes ({FEATURE_NAMES:?})"
                )))
            }
        };
        let inputs = INPUTS + meta.input_features.len();
        let sizes_ok = meta.input_mean.len() == inputs
            && meta.input_std.len() == inputs
            && meta.output_mean.len() == OUTPUTS.len()
            && meta.output_std.len() == OUTPUTS.len()
            && meta.members > 0
            && !meta.hidden.is_empty();
        if !sizes_ok {
            return Err(SurrogateError::Metadata(format!(
                "the normalisation has {} inputs, but the model's inputs are {inputs} (design vector and angle{}), or the \
                 architecture is empty",
                meta.input_mean.len(),
                if meta.input_features.is_empty() { ", no hull features listed in input_features".to_string() } else { format!(" and {} hull features", meta.input_features.len()) }
            )));
        }
        let output_log = match meta.output_log.as_slice() {
            [] => [false; 3],
            &[cd, cl, cm] => [cd, cl, cm],
            other => {
                return Err(SurrogateError::Metadata(format!("output_log has {} entries, expected 3", other.len())))
            }
        };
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
        let widths: Vec<usize> =
            std::iter::once(inputs).chain(meta.hidden.iter().copied()).chain([OUTPUTS.len()]).collect();
        let mut members = Vec::new();
        let mut plain = Vec::new();
        for m in 0..meta.members {
            let mut layers = Vec::new();
            let mut plain_layers = Vec::new();
            for (l, pair) in widths.windows(2).enumerate() {
                let get = |what: &str, shape: &[usize]| -> Result<(Tensor, Vec<f32>), SurrogateError> {
                    let name = tensor_name(m, l, what);
                    let t = tensors.get(&name).ok_or_else(|| SurrogateError::Weights(format!("no tensor {name}")))?;
                    if t.dims() != shape {
                        return Err(SurrogateError::Weights(format!(
                            "{name} has shape {:?}, expected {shape:?}",
                            t.dims()
                        )));
                    }
                    let t = t.to_dtype(DType::F32)?;
                    let values = t.flatten_all()?.to_vec1::<f32>()?;
                    if !values.iter().all(|v| v.is_finite()) {
                        return Err(SurrogateError::Weights(format!("{name} holds non-finite values")));
                    }
                    Ok((t, values))
                };
                let (w, w_plain) = get("weight", &[pair[1], pair[0]])?;
                let (b, b_plain) = get("bias", &[pair[1]])?;
                layers.push(Layer { w, b });
                plain_layers.push((w_plain, b_plain));
            }
            members.push(layers);
            plain.push(plain_layers);
        }
        let row =
            |v: &[f64]| Tensor::from_vec(v.iter().map(|&x| x as f32).collect::<Vec<_>>(), (1, v.len()), &Device::Cpu);
        if meta.input_std.iter().chain(&meta.output_std).any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(SurrogateError::Metadata("a normalisation spread is not positive".into()));
        }
        let library = glidewright_hull::Library::shipped().map_err(|e| SurrogateError::Metadata(e.to_string()))?;
        let (centre, basis) = library.hull().span();
        let fused = fused::Fused::new(
            &plain,
            &meta.input_mean,
            &meta.input_std,
            &meta.output_mean,
            &meta.output_std,
            Some((&centre, &basis)),
            features.as_ref(),
        );
        Ok(Surrogate {
            fused,
            features,
            input_mean: row(&meta.input_mean)?,
            input_std: row(&meta.input_std)?,
            output_mean: row(&meta.output_mean)?,
            output_std: row(&meta.output_std)?,
            output_log,
            members,
            meta,
        })
    }

    /// Raw inputs (n x INPUTS) -> each member's denormalised network outputs (n x 3).
    fn network(&self, x: &Tensor) -> Result<Vec<Tensor>, SurrogateError> {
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

    /// Raw inputs (n x INPUTS) -> each member's coefficients (n x 3): [`Surrogate::network`]
    /// with the outputs of [`Metadata::output_log`] exponentiated.
    fn forward(&self, x: &Tensor) -> Result<Vec<Tensor>, SurrogateError> {
        let outs = self.network(x)?;
        if !self.output_log.contains(&true) {
            return Ok(outs);
        }
        let coefficients = |y: &Tensor| -> candle_core::Result<Tensor> {
            let columns = (0..3)
                .map(|k| {
                    let c = y.narrow(1, k, 1)?;
                    if self.output_log[k] {
                        c.exp()
                    } else {
                        Ok(c)
                    }
                })
                .collect::<candle_core::Result<Vec<_>>>()?;
            Tensor::cat(&columns, 1)
        };
        Ok(outs.iter().map(coefficients).collect::<candle_core::Result<_>>()?)
    }

    /// Output `k` of a member from its denormalised network output (in f32 like the rest of
    /// the fused path: within 2.5e-7 of the f64 exponential).
    fn coefficient(&self, k: usize, y: f64) -> f64 {
        if self.output_log[k] {
            fused::exp_small((y as f32).clamp(-20.0, 20.0)) as f64
        } else {
            y
        }
    }

    /// Network inputs per row: [`INPUTS`], and the hull features if the model takes them.
    pub fn inputs(&self) -> usize {
        INPUTS + self.meta.input_features.len()
    }

    /// The batch as f32 rows of [`Surrogate::inputs`], checked, with the hull features if the
    /// model takes them.
    fn input_rows(&self, batch: &[(&[f64], f64)]) -> Result<Vec<f32>, SurrogateError> {
        self.check(batch)?;
        let mut hull = Vec::new();
        if let Some(space) = &self.features {
            space.features_of(batch, &mut Vec::new(), &mut hull);
        }
        let mut data = Vec::with_capacity(batch.len() * self.inputs());
        for (index, (params, aoa)) in batch.iter().enumerate() {
            data.extend(params.iter().map(|&p| p as f32));
            data.push(*aoa as f32);
            if self.features.is_some() {
                let f: [f32; FEATURES] = hull[index]
                    .ok_or_else(|| SurrogateError::Input { index, reason: "the hull has no volume".into() })?;
                data.extend(f);
            }
        }
        Ok(data)
    }

    /// Every row's design vector has the layout's length and every number is finite.
    fn check(&self, batch: &[(&[f64], f64)]) -> Result<(), SurrogateError> {
        for (index, (params, aoa)) in batch.iter().enumerate() {
            if params.len() != PARAMS {
                return Err(SurrogateError::Input {
                    index,
                    reason: format!("design vector has {} entries, layout {LAYOUT_VERSION} has {PARAMS}", params.len()),
                });
            }
            if !(aoa.is_finite() && params.iter().all(|p| p.is_finite())) {
                return Err(SurrogateError::Input { index, reason: "not a finite number".into() });
            }
        }
        Ok(())
    }

    fn input_tensor(&self, batch: &[(&[f64], f64)]) -> Result<Tensor, SurrogateError> {
        Ok(Tensor::from_vec(self.input_rows(batch)?, (batch.len(), self.inputs()), &Device::Cpu)?)
    }

    /// The optimiser's objective, a cautious L/D for prediction `p` with lift wanted in
    /// direction `sign` (+1 at positive angles, -1 at negative): (sign Cl - caution spread of
    /// Cl) / (Cd + caution spread of Cd), the drag held at least at the smallest Cd the model
    /// was trained on (no lower drag was ever measured). A design only the model's
    /// extrapolation makes good scores low, so an optimiser maximising this stays where the
    /// data is. Where the spread outweighs the lift it goes negative, the more so the less
    /// lift: a clamp at zero lift made a flat there, on which a CMA-ES run saw no change and
    /// stopped (tolfun) within 1-4 generations, so at 0 deg one start in ten died before
    /// leaving it. NaN where the mean drag is not positive: no hull has that.
    pub fn cautious_ld_toward(&self, p: &Prediction, caution: f64, sign: f64) -> f64 {
        if p.cd.is_nan() || p.cd <= 0.0 {
            return f64::NAN;
        }
        (sign * p.cl - caution * p.cl_std) / self.cautious_cd(p, caution)
    }

    /// Drag grown by `caution` spreads and held at least at the smallest trained Cd.
    fn cautious_cd(&self, p: &Prediction, caution: f64) -> f64 {
        let floor = self.meta.output_min.first().copied().unwrap_or(0.0);
        (p.cd + caution * p.cd_std).max(floor)
    }

    /// Whether [`Surrogate::predict`] folds the first layer onto the base shapes' span for
    /// blocks of designs in it (the same function within 1e-6 of the output scale; on by
    /// default). For benchmarks.
    pub fn set_span_fold(&mut self, on: bool) {
        self.fused.set_span_fold(on);
    }

    /// The flag's spread scale ([`FlagCalibration::spread_scale`]; 1 for a model from before it).
    pub fn flag_scale(&self) -> f64 {
        self.meta.flag.as_ref().map_or(1.0, |f| f.spread_scale)
    }

    /// Predictions for a batch of (design vector, AoA in degrees), by the fused f32 kernel
    /// (batched, no tensors; see the crate doc).
    pub fn predict(&self, batch: &[(&[f64], f64)]) -> Result<Vec<Prediction>, SurrogateError> {
        if batch.is_empty() {
            return Ok(Vec::new());
        }
        self.check(batch)?;
        let rows = batch.len();
        let outs = self
            .fused
            .run_designs(batch, self.features.as_ref())
            .map_err(|index| SurrogateError::Input { index, reason: "the hull has no volume".into() })?;
        Ok(summarise(self.meta.members, rows, self.flag_scale(), |m, i, k| {
            self.coefficient(k, outs[(m * rows + i) * 3 + k] as f64)
        }))
    }

    /// The same predictions through candle's tensor ops (the forward pass [`Surrogate::ld_gradient`]
    /// differentiates): the reference the fused kernel of [`Surrogate::predict`] is tested and
    /// benchmarked against, ~10x slower.
    pub fn predict_candle(&self, batch: &[(&[f64], f64)]) -> Result<Vec<Prediction>, SurrogateError> {
        if batch.is_empty() {
            return Ok(Vec::new());
        }
        let x = self.input_tensor(batch)?;
        let outs: Vec<Vec<Vec<f32>>> =
            self.forward(&x)?.iter().map(|t| t.to_vec2::<f32>()).collect::<Result<_, _>>()?;
        Ok(summarise(outs.len(), batch.len(), self.flag_scale(), |m, i, k| outs[m][i][k] as f64))
    }

    /// L/D (as [`Prediction::ld`]: ratio of the ensemble means) and its gradient with respect
    /// to the design vector and the AoA (deg).
    pub fn ld_gradient(&self, params: &[f64], aoa_deg: f64) -> Result<(f64, Vec<f64>, f64), SurrogateError> {
        self.gradient(params, aoa_deg, None)
    }

    /// [`Surrogate::cautious_ld_toward`] and its gradient with respect to the design vector and
    /// the AoA (deg), through the members' spread as well: the gradient of the optimiser's
    /// objective, for native callers. (The design crate's polish takes central differences of
    /// the fused kernel instead, which keeps candle's backward pass out of the wasm module.)
    /// Where the drag floor holds, the gradient is that of the floored value (zero through Cd).
    pub fn cautious_ld_gradient(
        &self,
        params: &[f64],
        aoa_deg: f64,
        caution: f64,
        sign: f64,
    ) -> Result<(f64, Vec<f64>, f64), SurrogateError> {
        self.gradient(params, aoa_deg, Some((caution, sign)))
    }

    /// The gradient of L/D of the ensemble means (`cautious` None) or of the cautious L/D
    /// (`cautious` = (caution, sign)).
    fn gradient(
        &self,
        params: &[f64],
        aoa_deg: f64,
        cautious: Option<(f64, f64)>,
    ) -> Result<(f64, Vec<f64>, f64), SurrogateError> {
        if self.features.is_some() {
            // The features are no candle ops, so autodiff would miss their share of the slope.
            return Err(SurrogateError::Metadata("the gradient of a model with hull features is not available".into()));
        }
        let x = Var::from_tensor(&self.input_tensor(&[(params, aoa_deg)])?)?;
        let outs = self.forward(x.as_tensor())?;
        // (members, 3) -> the means, (1, 3).
        let stacked = Tensor::cat(&outs, 0)?;
        let mean = stacked.mean_keepdim(0)?;
        let value = match cautious {
            None => mean.narrow(1, 1, 1)?.div(&mean.narrow(1, 0, 1)?)?,
            Some((c, sign)) => {
                // The population spread, as `summarise` computes it; the tiny variance added
                // keeps sqrt differentiable where all members agree.
                let std = stacked.broadcast_sub(&mean)?.sqr()?.mean_keepdim(0)?.affine(1.0, 1e-12)?.sqrt()?;
                let floor = self.meta.output_min.first().copied().unwrap_or(0.0);
                let cd = (mean.narrow(1, 0, 1)? + std.narrow(1, 0, 1)?.affine(c, 0.0)?)?.maximum(floor as f32)?;
                let lift = (mean.narrow(1, 1, 1)?.affine(sign, 0.0)? - std.narrow(1, 1, 1)?.affine(c, 0.0)?)?;
                lift.div(&cd)?
            }
        };
        let grads = value.backward()?;
        let g = grads
            .get(x.as_tensor())
            .ok_or_else(|| SurrogateError::Metadata("no gradient reached the inputs".into()))?
            .flatten_all()?
            .to_vec1::<f32>()?;
        let v = value.flatten_all()?.to_vec1::<f32>()?[0] as f64;
        Ok((v, g[..PARAMS].iter().map(|&v| v as f64).collect(), g[PARAMS] as f64))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> Surrogate {
        let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
        let json = std::fs::read_to_string(format!("{models}surrogate.json")).unwrap();
        let weights = std::fs::read(format!("{models}surrogate.safetensors")).unwrap();
        Surrogate::from_bytes(&json, &weights).unwrap()
    }

    #[test]
    fn the_typed_training_record_keeps_every_field_of_the_shipped_one() {
        let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(format!("{models}surrogate.json")).unwrap()).unwrap();
        let typed = serde_json::to_value(&shipped().meta.training).unwrap();
        assert_eq!(typed, json["training"], "a field was lost or renamed");
        // The same text too: a model retrained on the same data writes the same file.
        let written = serde_json::to_string(&shipped().meta.training).unwrap();
        assert_eq!(written, serde_json::to_string(&json["training"]).unwrap());
    }

    /// Each member's outputs in f64 throughout (from the same f32 inputs and weights).
    fn reference(s: &Surrogate, x: &[f32], rows: usize) -> Vec<f64> {
        let mut out = vec![0f64; s.members.len() * rows * 3];
        for (m, layers) in s.members.iter().enumerate() {
            for r in 0..rows {
                let mut h: Vec<f64> = (0..INPUTS)
                    .map(|i| {
                        (x[r * INPUTS + i] as f64 - s.meta.input_mean[i] as f32 as f64)
                            / (s.meta.input_std[i] as f32 as f64)
                    })
                    .collect();
                for (l, layer) in layers.iter().enumerate() {
                    let w = layer.w.to_vec2::<f32>().unwrap();
                    let b = layer.b.to_vec1::<f32>().unwrap();
                    h = w
                        .iter()
                        .zip(&b)
                        .map(|(row, &bj)| {
                            let v = row.iter().zip(&h).map(|(&wi, &hi)| wi as f64 * hi).sum::<f64>() + bj as f64;
                            if l + 1 < layers.len() {
                                v.tanh()
                            } else {
                                v
                            }
                        })
                        .collect();
                }
                for k in 0..3 {
                    out[(m * rows + r) * 3 + k] =
                        h[k] * s.meta.output_std[k] as f32 as f64 + s.meta.output_mean[k] as f32 as f64;
                }
            }
        }
        out
    }

    #[test]
    fn the_objective_has_a_slope_where_the_spread_outweighs_the_lift() {
        let s = shipped();
        let p = |cl: f64| Prediction {
            cd: 0.2,
            cl,
            cm: 0.0,
            ld: cl / 0.2,
            ld_std: 0.0,
            cd_std: 0.01,
            cl_std: 0.1,
            agrees: true,
        };
        // Confident lift: lift shrunk and drag grown by two spreads, in either wanted direction.
        let confident = (0.5 - 2.0 * 0.1) / (0.2 + 2.0 * 0.01);
        assert!((s.cautious_ld_toward(&p(0.5), 2.0, 1.0) - confident).abs() < 1e-12);
        assert_eq!(s.cautious_ld_toward(&p(-0.5), 2.0, -1.0), s.cautious_ld_toward(&p(0.5), 2.0, 1.0));
        // Within two spreads of zero lift (where a clamp would be flat) the objective keeps falling.
        let lifts = [0.15, 0.1, 0.0, -0.1];
        let objective: Vec<f64> = lifts.iter().map(|&cl| s.cautious_ld_toward(&p(cl), 2.0, 1.0)).collect();
        assert!(objective.windows(2).all(|w| w[1] < w[0]) && objective[0] < 0.0, "{objective:?}");
        assert!(s.cautious_ld_toward(&Prediction { cd: -0.1, ..p(0.5) }, 2.0, 1.0).is_nan());
    }

    #[test]
    fn fused_is_as_close_to_f64_as_candle() {
        let s = shipped();
        let library = glidewright_hull::Library::shipped().unwrap();
        let rows = 300;
        let batch: Vec<(&[f64], f64)> = (0..rows)
            .map(|i| (library.shapes[i % library.shapes.len()].params.as_slice(), -30.0 + (i % 61) as f64))
            .collect();
        let x = s.input_rows(&batch).unwrap();
        let fused = s.fused.run(&x, rows);
        let candle: Vec<f64> = {
            let outs = s.network(&s.input_tensor(&batch).unwrap()).unwrap();
            let mut v = vec![0f64; s.members.len() * rows * 3];
            for (m, o) in outs.iter().enumerate() {
                for (r, row) in o.to_vec2::<f32>().unwrap().iter().enumerate() {
                    for k in 0..3 {
                        v[(m * rows + r) * 3 + k] = row[k] as f64;
                    }
                }
            }
            v
        };
        let exact = reference(&s, &x, rows);
        let worst = |a: &dyn Fn(usize) -> f64| {
            (0..exact.len()).map(|i| (a(i) - exact[i]).abs() / s.meta.output_std[i % 3]).fold(0.0, f64::max)
        };
        let (wf, wc) = (worst(&|i| fused[i] as f64), worst(&|i| candle[i]));
        let wfc = (0..exact.len())
            .map(|i| (fused[i] as f64 - candle[i]).abs() / s.meta.output_std[i % 3])
            .fold(0.0, f64::max);
        eprintln!("members vs f64, over the output spread: fused {wf:.2e}, candle {wc:.2e}; fused vs candle {wfc:.2e}");
        assert!(wf <= 2.0 * wc.max(1e-7), "fused {wf:e}, candle {wc:e}");
        // L/D and its spread over the members, ratios of member outputs: within what a 1e-6
        // change of each member's Cl and Cd can make, (max(1, |Cl|) + |L/D| max(1, |Cd|)) / |Cd|
        // at the worst-conditioned member or mean (candle's own f32 values are that far from f64).
        let n = s.members.len();
        let candle_coefficient = |m: usize, i: usize, k: usize| s.coefficient(k, candle[(m * rows + i) * 3 + k]);
        let (pf, pc) = (
            summarise(n, rows, 1.0, |m, i, k| s.coefficient(k, fused[(m * rows + i) * 3 + k] as f64)),
            summarise(n, rows, 1.0, candle_coefficient),
        );
        for (i, (p, q)) in pf.iter().zip(&pc).enumerate() {
            let cond = |cd: f64, cl: f64| (cl.abs().max(1.0) + (cl / cd).abs() * cd.abs().max(1.0)) / cd.abs();
            let cond = (0..n)
                .map(|m| cond(candle_coefficient(m, i, 0), candle_coefficient(m, i, 1)))
                .fold(cond(q.cd, q.cl), f64::max);
            assert!((p.ld - q.ld).abs() <= 1e-6 * cond, "row {i}: L/D {} vs {}", p.ld, q.ld);
            assert!((p.ld_std - q.ld_std).abs() <= 1e-6 * cond, "row {i}: L/D spread {} vs {}", p.ld_std, q.ld_std);
        }
    }
}
