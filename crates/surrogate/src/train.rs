//! Training the ensemble (native only, feature `train`): the paper's recipe by default (Adam,
//! lr 0.1, batch 128, 10 warm-up epochs, 200 epochs, MSE), the lockbox and the folds by shape,
//! three baselines (k-nearest neighbours in design space, ridge regression, a Gaussian process)
//! and the report.
//!
//! Layers, batch norm and the optimiser are candle-nn's; weights are initialised here from a
//! seeded ChaCha generator (candle's CPU generator cannot be seeded), so training is
//! deterministic for a seed.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

use candle_core::{DType, Device, ModuleT as _, Tensor, Var};
use candle_nn::{AdamW, BatchNorm, Optimizer as _, ParamsAdamW};
use rand::{seq::SliceRandom as _, Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

use crate::{
    fnv1a, fnv64, tensor_name, DataSource, FlagCalibration, FlagScore, HeldOutScores, Metadata, Prediction, Surrogate,
    SurrogateError, Training, FORMAT, OUTPUTS,
};
use glidewright_hull::{FeatureSpace, FEATURE_NAMES, LAYOUT_VERSION, PARAMS};

/// One training example: a CFD row.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// The shape it belongs to (lockbox and folds are by shape).
    pub shape_id: String,
    /// Design vector.
    pub params: Vec<f64>,
    /// Angle of attack (deg).
    pub aoa_deg: f64,
    /// Cd, Cl, Cm.
    pub target: [f64; 3],
    /// Whether it is a base shape: a corner of the design space, which every design blends,
    /// so it is never held out (held out, it would measure extrapolation outside the space).
    pub base: bool,
}

/// Learning-rate schedule after the warm-up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Schedule {
    /// Constant at the peak rate (the paper states no decay).
    Constant,
    /// Cosine decay to zero over the remaining epochs.
    Cosine,
}

/// How to train.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainOptions {
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Ensemble members.
    pub members: usize,
    /// Epochs in all.
    pub epochs: usize,
    /// Linear warm-up epochs.
    pub warmup: usize,
    /// Mini-batch size.
    pub batch: usize,
    /// Peak learning rate (Adam).
    pub lr: f64,
    /// After the warm-up.
    pub schedule: Schedule,
    /// Learn ln Cd instead of Cd (see [`crate::Metadata::output_log`]).
    pub log_cd: bool,
    /// Train each member on its own bootstrap draw of the non-base shapes (all of each drawn
    /// shape's rows; the base shapes, the space's corners, always), so the members disagree
    /// where the data is thin and the ensemble's spread says so. Off: every member sees every
    /// row and they differ only in initialisation and batch order.
    pub resample_shapes: bool,
    /// Give the network the hull's shape features ([`glidewright_hull::FeatureSpace`], as the
    /// loaded model computes them) beside the design vector and the angle.
    pub hull_features: bool,
    /// Adam's decoupled weight decay (AdamW; 0: plain Adam, the paper's).
    pub weight_decay: f64,
    /// Weight of an L/D term in the loss: the mean squared error of the predicted Cl / Cd
    /// against the CFD's, over the training rows' L/D spread, added to the outputs' MSE (0:
    /// the paper's loss). The product's figure is L/D, and at small angles a small Cl error is
    /// a large L/D one, which the outputs' MSE does not weigh. Needs `log_cd` (a Cd the
    /// network can drive through zero would divide by it).
    pub ld_loss: f64,
    /// Seed of the folds, the initialisation and the batches (not of the lockbox, which is
    /// fixed: [`lockbox_shapes`]).
    pub seed: u64,
}

impl TrainOptions {
    /// The paper's recipe (the schedule after warm-up is not stated there: constant; nor is
    /// the width: 64 costs a third of 128's multiply-adds, which the browser's optimiser needs,
    /// and the data set is far from needing more, see `models/surrogate-report.md`).
    pub fn paper() -> TrainOptions {
        TrainOptions {
            hidden: vec![64, 64, 64],
            members: 5,
            epochs: 200,
            warmup: 10,
            batch: 128,
            lr: 0.1,
            schedule: Schedule::Constant,
            log_cd: false,
            resample_shapes: false,
            hull_features: false,
            weight_decay: 0.0,
            ld_loss: 0.0,
            seed: 1,
        }
    }

    fn lr_at(&self, epoch: usize) -> f64 {
        if epoch < self.warmup {
            return self.lr * (epoch + 1) as f64 / self.warmup as f64;
        }
        match self.schedule {
            Schedule::Constant => self.lr,
            Schedule::Cosine => {
                let t = (epoch - self.warmup) as f64 / (self.epochs - self.warmup).max(1) as f64;
                0.5 * self.lr * (1.0 + (std::f64::consts::PI * t).cos())
            }
        }
    }
}

/// Salt of the bootstrap draws' seeds, so they do not follow the weights' seed stream.
const BOOTSTRAP_SALT: u64 = 0xB007_0001;

/// Row indices of one member's bootstrap draw: every base shape's rows once, and as many draws
/// (with replacement) from the non-base shapes as there are of them, each draw adding all of
/// that shape's rows.
fn bootstrap_rows(trainset: &[&Sample], seed: u64, member: usize) -> Vec<u32> {
    let mut by_shape: BTreeMap<&str, Vec<u32>> = BTreeMap::new();
    let mut rows = Vec::new();
    for (i, s) in trainset.iter().enumerate() {
        match s.base {
            true => rows.push(i as u32),
            false => by_shape.entry(s.shape_id.as_str()).or_default().push(i as u32),
        }
    }
    let shapes: Vec<&Vec<u32>> = by_shape.values().collect();
    let mut rng =
        ChaCha8Rng::seed_from_u64(seed ^ BOOTSTRAP_SALT ^ (member as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    for _ in 0..shapes.len() {
        rows.extend_from_slice(shapes[rng.random_range(0..shapes.len())]);
    }
    rows
}

/// Salt of the folds' hash, so the folds do not follow the weights' seed stream.
const SPLIT_SALT: u64 = 0x5EED_0001;

/// The lockbox's own seed of [`shape_key`]: no training seed, so its shapes are the same
/// whatever `--seed` a study or a model uses.
const LOCKBOX_SEED: u64 = 0x10C4_B0C5_0000_0001;

/// Share of the non-base shapes in the lockbox: 15 % puts ~50 of today's ~320 non-base shapes
/// there (the floor is 40), and leaves the rest to train and cross-validate on.
pub const LOCKBOX_FRACTION: f64 = 0.15;

/// The lockbox: the non-base shapes whose key under a fixed seed falls in the lowest
/// [`LOCKBOX_FRACTION`] of its range, never trained on, never used to choose a recipe (the
/// cross-validation leaves them out too), scored once per shipped model.
///
/// A shape's side depends on nothing but its id, so it stays put as the data set grows and new
/// shapes join the lockbox in the same share. (A seeded shuffle of all ids did not: with 18
/// more rows, 13 of 19 held-out shapes had been training shapes the retrain before.) Base
/// shapes never: they are the corners of the space every design blends, and held out they
/// would measure extrapolation outside it.
pub fn lockbox_shapes(samples: &[Sample]) -> BTreeSet<String> {
    samples
        .iter()
        .filter(|s| !s.base && shape_key(&s.shape_id, LOCKBOX_SEED) < LOCKBOX_FRACTION)
        .map(|s| s.shape_id.clone())
        .collect()
}

/// The samples outside the lockbox: everything a model trains on and a recipe is chosen on.
pub fn outside_lockbox(samples: &[Sample]) -> Vec<Sample> {
    let lockbox = lockbox_shapes(samples);
    samples.iter().filter(|s| !lockbox.contains(&s.shape_id)).cloned().collect()
}

/// A shape's place in [0, 1) for the lockbox and the folds: a hash of the seed and its id alone.
fn shape_key(id: &str, seed: u64) -> f64 {
    let salted: Vec<u8> = (seed ^ SPLIT_SALT).to_le_bytes().into_iter().chain(id.bytes()).collect();
    // FNV-1a leaves ids that differ in their last bytes close in the high bits; the
    // finaliser of MurmurHash3 spreads them over the range.
    let mut h = fnv1a(&salted);
    h ^= h >> 33;
    h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
    h ^= h >> 33;
    h = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    h ^= h >> 33;
    h as f64 / 2f64.powi(64)
}

/// The cross-validation folds of `samples` (callers pass [`outside_lockbox`]'s): fold `f`
/// holds the non-base shapes whose key under `seed` lies in [f / folds, (f + 1) / folds).
/// Empty folds are left out.
pub fn fold_shapes(samples: &[Sample], folds: usize, seed: u64) -> Vec<BTreeSet<String>> {
    let mut out = vec![BTreeSet::new(); folds];
    for s in samples.iter().filter(|s| !s.base) {
        let f = ((shape_key(&s.shape_id, seed) * folds as f64) as usize).min(folds - 1);
        out[f].insert(s.shape_id.clone());
    }
    out.retain(|f| !f.is_empty());
    out
}

/// The design vector and the angle of `s`.
fn inputs(s: &Sample) -> Vec<f64> {
    s.params.iter().copied().chain([s.aoa_deg]).collect()
}

/// The network's input rows: [`inputs`], and the hull's features after them if `hull` is on,
/// measured as [`Surrogate::predict`] measures them.
fn input_table(rows: &[&Sample], hull: bool) -> Result<Vec<Vec<f64>>, SurrogateError> {
    let mut features = Vec::new();
    if hull {
        let batch: Vec<(&[f64], f64)> = rows.iter().map(|s| (s.params.as_slice(), s.aoa_deg)).collect();
        FeatureSpace::default().features_of(&batch, &mut Vec::new(), &mut features);
    }
    rows.iter()
        .enumerate()
        .map(|(i, s)| {
            let mut x = inputs(s);
            if hull {
                let values = features[i]
                    .ok_or_else(|| SurrogateError::Metadata(format!("{}: the hull has no volume", s.shape_id)))?;
                x.extend(values.map(f64::from));
            }
            Ok(x)
        })
        .collect()
}

/// Column means and spreads (a constant column gets spread 1).
fn column_stats(rows: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let n = rows.len().max(1) as f64;
    let k = rows.first().map_or(0, |r| r.len());
    let mean: Vec<f64> = (0..k).map(|j| rows.iter().map(|r| r[j]).sum::<f64>() / n).collect();
    let std: Vec<f64> = (0..k)
        .map(|j| {
            let s = (rows.iter().map(|r| (r[j] - mean[j]).powi(2)).sum::<f64>() / n).sqrt();
            if s > 1e-9 {
                s
            } else {
                1.0
            }
        })
        .collect();
    (mean, std)
}

fn to_tensor(rows: &[Vec<f64>], mean: &[f64], std: &[f64]) -> candle_core::Result<Tensor> {
    let k = mean.len();
    let data: Vec<f32> = rows.iter().flat_map(|r| (0..k).map(move |j| ((r[j] - mean[j]) / std[j]) as f32)).collect();
    Tensor::from_vec(data, (rows.len(), k), &Device::Cpu)
}

/// One member under training: linear layers, and batch norm (with its scale and shift) after
/// every hidden one.
struct Net {
    linears: Vec<(Var, Var)>,
    norms: Vec<(BatchNorm, Var, Var)>,
}

impl Net {
    fn new(widths: &[usize], rng: &mut ChaCha8Rng) -> candle_core::Result<Net> {
        let mut linears = Vec::new();
        let mut norms = Vec::new();
        for (i, pair) in widths.windows(2).enumerate() {
            let (fan_in, fan_out) = (pair[0], pair[1]);
            // Glorot-uniform, the usual start for tanh.
            let bound = (6.0 / (fan_in + fan_out) as f64).sqrt();
            let w: Vec<f32> = (0..fan_in * fan_out).map(|_| rng.random_range(-bound..bound) as f32).collect();
            let w = Var::from_tensor(&Tensor::from_vec(w, (fan_out, fan_in), &Device::Cpu)?)?;
            let b = Var::zeros(fan_out, DType::F32, &Device::Cpu)?;
            linears.push((w, b));
            if i + 2 < widths.len() {
                let gamma = Var::ones(fan_out, DType::F32, &Device::Cpu)?;
                let beta = Var::zeros(fan_out, DType::F32, &Device::Cpu)?;
                let mean = Tensor::zeros(fan_out, DType::F32, &Device::Cpu)?;
                let var = Tensor::ones(fan_out, DType::F32, &Device::Cpu)?;
                let bn = BatchNorm::new(fan_out, mean, var, gamma.as_tensor().clone(), beta.as_tensor().clone(), 1e-5)?;
                norms.push((bn, gamma, beta));
            }
        }
        Ok(Net { linears, norms })
    }

    fn vars(&self) -> Vec<Var> {
        let linear = self.linears.iter().flat_map(|(w, b)| [w.clone(), b.clone()]);
        linear.chain(self.norms.iter().flat_map(|(_, g, b)| [g.clone(), b.clone()])).collect()
    }

    fn forward(&self, x: &Tensor, train: bool) -> candle_core::Result<Tensor> {
        let mut h = x.clone();
        for (i, (w, b)) in self.linears.iter().enumerate() {
            h = h.matmul(&w.as_tensor().t()?)?.broadcast_add(b.as_tensor())?;
            if let Some((bn, _, _)) = self.norms.get(i) {
                h = bn.forward_t(&h, train)?.tanh()?;
            }
        }
        Ok(h)
    }

    /// The inference layers with batch norm folded in: W' = s W, b' = s (b - mean) + beta with
    /// s = gamma / sqrt(var + eps).
    fn folded(&self) -> candle_core::Result<Vec<(Tensor, Tensor)>> {
        let mut out = Vec::new();
        for (i, (w, b)) in self.linears.iter().enumerate() {
            let (w, b) = (w.as_tensor().clone(), b.as_tensor().clone());
            match self.norms.get(i) {
                None => out.push((w, b)),
                Some((bn, gamma, beta)) => {
                    let s = gamma.as_tensor().div(&(bn.running_var() + bn.eps())?.sqrt()?)?;
                    let w2 = w.broadcast_mul(&s.unsqueeze(1)?)?;
                    let b2 = b.sub(bn.running_mean())?.mul(&s)?.add(beta.as_tensor())?;
                    out.push((w2, b2));
                }
            }
        }
        Ok(out)
    }
}

/// The L/D term of the loss ([`TrainOptions::ld_loss`]): the network's normalised (ln Cd, Cl)
/// back in coefficients, their ratio against the CFD's L/D, over the training rows' spread.
struct LdLoss {
    /// CFD L/D of each training row, over `spread`, as (rows, 1).
    target: Tensor,
    /// (1, 2): ln Cd's and Cl's normalisation.
    mean: Tensor,
    std: Tensor,
    spread: f64,
}

impl LdLoss {
    fn new(trainset: &[&Sample], y_mean: &[f64], y_std: &[f64]) -> candle_core::Result<LdLoss> {
        let ld: Vec<f64> = trainset.iter().map(|s| cfd_ld(s)).collect();
        let n = ld.len().max(1) as f64;
        let mean = ld.iter().sum::<f64>() / n;
        let spread = (ld.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt().max(1e-9);
        let target: Vec<f32> = ld.iter().map(|v| (v / spread) as f32).collect();
        let pair = |v: &[f64]| Tensor::from_vec(vec![v[0] as f32, v[1] as f32], (1, 2), &Device::Cpu);
        Ok(LdLoss {
            target: Tensor::from_vec(target, (ld.len(), 1), &Device::Cpu)?,
            mean: pair(y_mean)?,
            std: pair(y_std)?,
            spread,
        })
    }

    /// Mean squared L/D error (in spreads) of the batch `rows` predicted as `predicted`.
    fn mse(&self, predicted: &Tensor, rows: &Tensor) -> candle_core::Result<Tensor> {
        let both = predicted.narrow(1, 0, 2)?.broadcast_mul(&self.std)?.broadcast_add(&self.mean)?;
        let cd = both.narrow(1, 0, 1)?.exp()?;
        let ld = both.narrow(1, 1, 1)?.div(&cd)?;
        (ld / self.spread)?.sub(&self.target.index_select(rows, 0)?)?.sqr()?.mean_all()
    }
}

/// Per-epoch mean squared errors (normalised outputs) of one member.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Curve {
    /// Training-set MSE after each epoch (evaluation mode).
    pub train: Vec<f64>,
    /// Held-out MSE after each epoch.
    pub test: Vec<f64>,
}

/// Accuracy on held-out rows.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scores {
    /// R^2 of Cd, Cl, Cm.
    pub r2: [f64; 3],
    /// mean |L/D error| / mean |L/D|, over all held-out rows.
    pub ld_error: f64,
    /// The same per angle (deg, error, rows).
    pub ld_error_by_angle: Vec<(f64, f64, usize)>,
}

/// Scores of predictions (Cd, Cl, Cm per row) against the samples.
pub fn score(samples: &[&Sample], predicted: &[[f64; 3]]) -> Scores {
    let mut r2 = [0.0; 3];
    for (k, r) in r2.iter_mut().enumerate() {
        let mean = samples.iter().map(|s| s.target[k]).sum::<f64>() / samples.len().max(1) as f64;
        let sst: f64 = samples.iter().map(|s| (s.target[k] - mean).powi(2)).sum();
        let sse: f64 = samples.iter().zip(predicted).map(|(s, p)| (s.target[k] - p[k]).powi(2)).sum();
        *r = 1.0 - sse / sst.max(1e-300);
    }
    let ld = |v: &[f64; 3]| v[1] / v[0];
    let ratio = |rows: &[(&&Sample, &[f64; 3])]| {
        let err: f64 = rows.iter().map(|(s, p)| (ld(&s.target) - ld(p)).abs()).sum();
        let scale: f64 = rows.iter().map(|(s, _)| ld(&s.target).abs()).sum();
        err / scale.max(1e-300)
    };
    let pairs: Vec<(&&Sample, &[f64; 3])> = samples.iter().zip(predicted).collect();
    let mut by_angle: BTreeMap<i64, Vec<(&&Sample, &[f64; 3])>> = BTreeMap::new();
    for &(s, p) in &pairs {
        by_angle.entry((s.aoa_deg * 1000.0).round() as i64).or_default().push((s, p));
    }
    Scores {
        r2,
        ld_error: ratio(&pairs),
        ld_error_by_angle: by_angle
            .into_iter()
            .map(|(a, rows)| (a as f64 / 1000.0, ratio(&rows), rows.len()))
            .collect(),
    }
}

/// k-nearest neighbours in design space among training rows at the angle nearest the query's
/// that the training rows have (the same angle, for the campaign's; a neighbouring one for an
/// angle only a few acquired shapes have), mean of k.
pub fn knn_predict(train: &[&Sample], query: &Sample, k: usize) -> [f64; 3] {
    let gap = |s: &&Sample| (s.aoa_deg - query.aoa_deg).abs();
    let nearest = train.iter().map(gap).fold(f64::INFINITY, f64::min);
    let mut near: Vec<(f64, &Sample)> = train
        .iter()
        .filter(|s| gap(s) < nearest + 1e-6)
        .map(|s| (s.params.iter().zip(&query.params).map(|(a, b)| (a - b).powi(2)).sum::<f64>(), *s))
        .collect();
    if near.is_empty() {
        return [f64::NAN; 3];
    }
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    let k = k.min(near.len());
    let mut out = [0.0; 3];
    for (_, s) in &near[..k] {
        for (o, t) in out.iter_mut().zip(s.target) {
            *o += t / k as f64;
        }
    }
    out
}

/// Ridge regression on the normalised inputs plus AoA^2 and AoA^3 (lift is odd and drag even in
/// the angle, so a purely linear AoA term would be a straw man); lambda = 1e-3 per row.
pub struct Ridge {
    mean: Vec<f64>,
    std: Vec<f64>,
    coef: Vec<[f64; 3]>,
}

impl Ridge {
    fn row(&self, s: &Sample) -> Vec<f64> {
        let x: Vec<f64> = inputs(s).iter().zip(&self.mean).zip(&self.std).map(|((v, m), d)| (v - m) / d).collect();
        let a = x[PARAMS];
        x.into_iter().chain([a * a, a * a * a, 1.0]).collect()
    }

    /// Fits on `train`.
    pub fn fit(train: &[&Sample]) -> Ridge {
        let (mean, std) = column_stats(&train.iter().map(|s| inputs(s)).collect::<Vec<_>>());
        let mut r = Ridge { mean, std, coef: Vec::new() };
        let rows: Vec<Vec<f64>> = train.iter().map(|s| r.row(s)).collect();
        let k = rows.first().map_or(0, |x| x.len());
        let mut ata = nalgebra::DMatrix::<f64>::zeros(k, k);
        let mut aty = nalgebra::DMatrix::<f64>::zeros(k, 3);
        for (x, s) in rows.iter().zip(train) {
            for i in 0..k {
                for j in 0..k {
                    ata[(i, j)] += x[i] * x[j];
                }
                for o in 0..3 {
                    aty[(i, o)] += x[i] * s.target[o];
                }
            }
        }
        for i in 0..k {
            ata[(i, i)] += 1e-3 * train.len() as f64;
        }
        let solved = ata.cholesky().map(|c| c.solve(&aty)).unwrap_or_else(|| nalgebra::DMatrix::zeros(k, 3));
        r.coef = (0..k).map(|i| [solved[(i, 0)], solved[(i, 1)], solved[(i, 2)]]).collect();
        r
    }

    /// Predicts one row.
    pub fn predict(&self, s: &Sample) -> [f64; 3] {
        let x = self.row(s);
        let mut out = [0.0; 3];
        for (xi, c) in x.iter().zip(&self.coef) {
            for o in 0..3 {
                out[o] += xi * c[o];
            }
        }
        out
    }
}

/// A Gaussian process per output (ln Cd, Cl, Cm), the other model family the recipe study
/// sets beside the network: a squared-exponential kernel with one length over the normalised
/// design vector and its own over the angle, plus noise, each output's three chosen on a grid
/// by the log marginal likelihood of the training rows (the grid, not gradient steps on 98
/// ARD lengths: scikit-learn's ARD fit did not finish one fold in 15 minutes here).
pub struct Gp {
    mean: Vec<f64>,
    std: Vec<f64>,
    train: Vec<Vec<f64>>,
    /// Per output: (length over the design, length over the angle, output mean and spread,
    /// the kernel's weights of the training rows).
    outputs: Vec<(f64, f64, f64, f64, Vec<f64>)>,
}

impl Gp {
    fn kernel(a: &[f64], b: &[f64], length: f64, aoa_length: f64) -> f64 {
        let d: f64 = a[..PARAMS].iter().zip(&b[..PARAMS]).map(|(x, y)| (x - y).powi(2)).sum();
        (-0.5 * d / (length * length) - 0.5 * (a[PARAMS] - b[PARAMS]).powi(2) / (aoa_length * aoa_length)).exp()
    }

    /// Fits on `train` (learning ln Cd, as the network does by default).
    pub fn fit(train: &[&Sample]) -> Gp {
        let (mean, std) = column_stats(&train.iter().map(|s| inputs(s)).collect::<Vec<_>>());
        let rows: Vec<Vec<f64>> = train
            .iter()
            .map(|s| inputs(s).iter().zip(&mean).zip(&std).map(|((v, m), d)| (v - m) / d).collect())
            .collect();
        let n = rows.len();
        // Squared distances over the design and over the angle, once for every grid point.
        let design = nalgebra::DMatrix::from_fn(n, n, |i, j| {
            rows[i][..PARAMS].iter().zip(&rows[j][..PARAMS]).map(|(x, y)| (x - y).powi(2)).sum::<f64>()
        });
        let angle = nalgebra::DMatrix::from_fn(n, n, |i, j| (rows[i][PARAMS] - rows[j][PARAMS]).powi(2));
        let mut outputs = Vec::new();
        for k in 0..3 {
            let y: Vec<f64> = train.iter().map(|s| if k == 0 { s.target[0].ln() } else { s.target[k] }).collect();
            let (y_mean, y_std) = column_stats(&y.iter().map(|v| vec![*v]).collect::<Vec<_>>());
            let y = nalgebra::DVector::from_iterator(n, y.iter().map(|v| (v - y_mean[0]) / y_std[0]));
            let mut best: Option<(f64, f64, f64, Vec<f64>)> = None;
            for length in [4.0, 6.0, 9.0, 13.0] {
                for aoa_length in [0.25, 0.5, 1.0] {
                    let kernel = nalgebra::DMatrix::from_fn(n, n, |i, j| {
                        (-0.5 * design[(i, j)] / (length * length) - 0.5 * angle[(i, j)] / (aoa_length * aoa_length))
                            .exp()
                    });
                    for noise in [1e-4, 1e-3, 1e-2] {
                        let Some(chol) = (&kernel + nalgebra::DMatrix::identity(n, n) * noise).cholesky() else {
                            continue;
                        };
                        let alpha = chol.solve(&y);
                        let log_det: f64 = chol.l_dirty().diagonal().iter().map(|d| 2.0 * d.ln()).sum();
                        let evidence = -0.5 * y.dot(&alpha) - 0.5 * log_det;
                        if best.as_ref().is_none_or(|b| evidence > b.0) {
                            best = Some((evidence, length, aoa_length, alpha.iter().copied().collect()));
                        }
                    }
                }
            }
            let (_, length, aoa_length, alpha) = best.unwrap_or((0.0, 1.0, 1.0, vec![0.0; n]));
            outputs.push((length, aoa_length, y_mean[0], y_std[0], alpha));
        }
        Gp { mean, std, train: rows, outputs }
    }

    /// Predicts one row.
    pub fn predict(&self, s: &Sample) -> [f64; 3] {
        let x: Vec<f64> = inputs(s).iter().zip(&self.mean).zip(&self.std).map(|((v, m), d)| (v - m) / d).collect();
        let mut out = [0.0; 3];
        for (k, (length, aoa_length, y_mean, y_std, alpha)) in self.outputs.iter().enumerate() {
            let z: f64 = self.train.iter().zip(alpha).map(|(t, a)| a * Gp::kernel(&x, t, *length, *aoa_length)).sum();
            let v = z * y_std + y_mean;
            out[k] = if k == 0 { v.exp() } else { v };
        }
        out
    }
}

/// Pooled scores of a model fitted per fold of [`fold_shapes`] over the samples outside the
/// lockbox (`fit_predict(train, test)` gives the test rows' predictions): the cross-validation
/// of [`cross_validate`] for a model that is not the network.
pub fn cross_validate_with(
    samples: &[Sample],
    folds: usize,
    seed: u64,
    mut fit_predict: impl FnMut(&[&Sample], &[&Sample]) -> Vec<[f64; 3]>,
) -> Scores {
    let pool = outside_lockbox(samples);
    let (mut rows, mut predicted) = (Vec::new(), Vec::new());
    for test_shapes in fold_shapes(&pool, folds, seed) {
        let (test, train): (Vec<&Sample>, Vec<&Sample>) = pool.iter().partition(|s| test_shapes.contains(&s.shape_id));
        predicted.extend(fit_predict(&train, &test));
        rows.extend(test);
    }
    score(&rows, &predicted)
}

/// A trained ensemble: the two files and what training saw.
pub struct Trained {
    /// What `surrogate.json` holds ([`Trained::json`]).
    pub meta: Metadata,
    /// `surrogate.safetensors`.
    pub safetensors: Vec<u8>,
    /// Held-out scores of the network and the baselines: ("network" | "knn" | "ridge", scores).
    pub scores: Vec<(String, Scores)>,
    /// The held-out rows and each model's predictions of them, in the order of `scores`.
    pub held_out: (Vec<Sample>, Vec<Vec<[f64; 3]>>),
    /// The network's predictions of the held-out rows (its spread included), each with CFD's L/D.
    pub held_out_flagged: Vec<(Prediction, f64)>,
    /// The same for the base shapes' rows, which it trained on.
    pub base_flagged: Vec<(Prediction, f64)>,
    /// Member 0's learning curves.
    pub curve: Curve,
    /// Rows used for training and held out.
    pub rows: (usize, usize),
    /// Shapes held out.
    pub test_shapes: BTreeSet<String>,
    /// Training wall time (s).
    pub seconds: f64,
}

impl Trained {
    /// `surrogate.json`.
    pub fn json(&self) -> String {
        serde_json::to_string_pretty(&self.meta).expect("serialisable")
    }

    /// Calibrates the model's "ensemble disagrees" flag: its spread scale is the one the
    /// cross-validation chose ([`CrossValidation::flag_choice`]); the lockbox and the base
    /// shapes score it here, once.
    pub fn calibrate_flag(&mut self, spread_scale: f64, cross_validation: FlagScore) {
        self.meta.flag = Some(FlagCalibration {
            spread_scale,
            cross_validation,
            lockbox: FlagScore::of(self.held_out_flagged.iter().copied(), spread_scale),
            base_shapes: FlagScore::of(self.base_flagged.iter().copied(), spread_scale),
        });
    }
}

/// The spread scales the flag's calibration tries ([`CrossValidation::flag`]): a factor of
/// sqrt 2 apart, from a flag four times as eager as the unscaled one to four times as shy.
pub const FLAG_SCALES: [f64; 9] = [0.25, 0.35, 0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0];

/// CFD's L/D of a sample.
fn cfd_ld(s: &Sample) -> f64 {
    s.target[1] / s.target[0]
}

/// Trains the ensemble on every sample outside the lockbox (rows of a data set whose hash is
/// `dataset_hash`) and scores it on the lockbox ([`lockbox_shapes`]).
pub fn train(samples: &[Sample], o: &TrainOptions, source: &DataSource) -> Result<Trained, SurrogateError> {
    train_holding_out(samples, o, lockbox_shapes(samples), source)
}

/// Trains on every shape but `test_shapes`, and scores on those.
fn train_holding_out(
    samples: &[Sample],
    o: &TrainOptions,
    test_shapes: BTreeSet<String>,
    source: &DataSource,
) -> Result<Trained, SurrogateError> {
    let start = std::time::Instant::now();
    let bad = |s: String| Err(SurrogateError::Metadata(s));
    if samples.iter().any(|s| s.params.len() != PARAMS) {
        return bad(format!("every sample needs a {PARAMS}-entry design vector"));
    }
    if o.batch < 2 || o.epochs == 0 || o.members == 0 || o.hidden.is_empty() {
        return bad("batch must be at least 2 and epochs, members and layers at least 1".into());
    }
    let (test, trainset): (Vec<&Sample>, Vec<&Sample>) =
        samples.iter().partition(|s| test_shapes.contains(&s.shape_id));
    if trainset.len() < o.batch.min(8) || test.is_empty() {
        return bad(format!("{} training and {} held-out rows are too few", trainset.len(), test.len()));
    }
    let x_rows = input_table(&trainset, o.hull_features)?;
    if o.log_cd && samples.iter().any(|s| s.target[0].is_nan() || s.target[0] <= 0.0) {
        return bad("ln Cd needs every Cd positive".into());
    }
    let learned = |s: &Sample| -> Vec<f64> {
        let [cd, cl, cm] = s.target;
        vec![if o.log_cd { cd.ln() } else { cd }, cl, cm]
    };
    let y_rows: Vec<Vec<f64>> = trainset.iter().map(|s| learned(s)).collect();
    let (x_mean, x_std) = column_stats(&x_rows);
    let (y_mean, y_std) = column_stats(&y_rows);
    let x_train = to_tensor(&x_rows, &x_mean, &x_std)?;
    let y_train = to_tensor(&y_rows, &y_mean, &y_std)?;
    let x_test = to_tensor(&input_table(&test, o.hull_features)?, &x_mean, &x_std)?;
    let y_test = to_tensor(&test.iter().map(|s| learned(s)).collect::<Vec<_>>(), &y_mean, &y_std)?;
    let widths: Vec<usize> =
        std::iter::once(x_mean.len()).chain(o.hidden.iter().copied()).chain([OUTPUTS.len()]).collect();
    if o.ld_loss != 0.0 && !(o.log_cd && o.ld_loss.is_finite() && o.ld_loss > 0.0) {
        return bad("the L/D loss needs ln Cd and a finite positive weight".into());
    }
    let ld_loss = (o.ld_loss > 0.0).then(|| LdLoss::new(&trainset, &y_mean, &y_std)).transpose()?;
    let mse = |net: &Net, x: &Tensor, y: &Tensor| -> candle_core::Result<f64> {
        net.forward(x, false)?.sub(y)?.sqr()?.mean_all()?.to_scalar::<f32>().map(f64::from)
    };

    let mut tensors: BTreeMap<String, Tensor> = BTreeMap::new();
    let mut curve = Curve::default();
    for member in 0..o.members {
        let mut rng = ChaCha8Rng::seed_from_u64(o.seed.wrapping_mul(1000).wrapping_add(member as u64));
        let net = Net::new(&widths, &mut rng)?;
        let mut opt =
            AdamW::new(net.vars(), ParamsAdamW { lr: o.lr, weight_decay: o.weight_decay, ..ParamsAdamW::default() })?;
        let mut order: Vec<u32> = match o.resample_shapes {
            false => (0..trainset.len() as u32).collect(),
            true => bootstrap_rows(&trainset, o.seed, member),
        };
        for epoch in 0..o.epochs {
            opt.set_learning_rate(o.lr_at(epoch));
            order.shuffle(&mut rng);
            for chunk in even_batches(&order, o.batch) {
                if chunk.len() < 2 {
                    continue; // batch norm needs two rows
                }
                let idx = Tensor::from_vec(chunk.to_vec(), chunk.len(), &Device::Cpu)?;
                let (xb, yb) = (x_train.index_select(&idx, 0)?, y_train.index_select(&idx, 0)?);
                let predicted = net.forward(&xb, true)?;
                let mut loss = predicted.sub(&yb)?.sqr()?.mean_all()?;
                if let Some(ld) = &ld_loss {
                    loss = (loss + (ld.mse(&predicted, &idx)? * o.ld_loss)?)?;
                }
                opt.backward_step(&loss)?;
            }
            if member == 0 {
                curve.train.push(mse(&net, &x_train, &y_train)?);
                curve.test.push(mse(&net, &x_test, &y_test)?);
            }
        }
        for (l, (w, b)) in net.folded()?.into_iter().enumerate() {
            tensors.insert(tensor_name(member, l, "weight"), w);
            tensors.insert(tensor_name(member, l, "bias"), b);
        }
    }
    let safetensors = safetensors::tensor::serialize(tensors.iter().map(|(k, v)| (k.as_str(), v)), None)
        .map_err(|e| SurrogateError::Weights(e.to_string()))?;
    let seconds = start.elapsed().as_secs_f64();

    let mut meta = Metadata {
        format: FORMAT.to_string(),
        layout_version: LAYOUT_VERSION,
        hidden: o.hidden.clone(),
        activation: "tanh".into(),
        members: o.members,
        input_mean: x_mean,
        input_std: x_std,
        output_min: (0..OUTPUTS.len())
            .map(|k| trainset.iter().map(|s| s.target[k]).fold(f64::INFINITY, f64::min))
            .collect(),
        output_max: (0..OUTPUTS.len())
            .map(|k| trainset.iter().map(|s| s.target[k]).fold(f64::NEG_INFINITY, f64::max))
            .collect(),
        output_log: vec![o.log_cd, false, false],
        dataset_rows: samples.len(),
        input_features: if o.hull_features {
            FEATURE_NAMES.iter().map(|n| n.to_string()).collect()
        } else {
            Vec::new()
        },
        output_mean: y_mean,
        output_std: y_std,
        training: Training::default(),
        test_shapes: test_shapes.iter().cloned().collect(),
        weights_fnv64: fnv64(&safetensors),
        flag: None,
    };
    // Score the saved files, not the training graph: what ships is what is measured.
    let model = Surrogate::from_bytes(&serde_json::to_string(&meta).expect("serialisable"), &safetensors)?;
    let inputs: Vec<(&[f64], f64)> = test.iter().map(|s| (s.params.as_slice(), s.aoa_deg)).collect();
    let net_full = model.predict(&inputs)?;
    let net_pred: Vec<[f64; 3]> = net_full.iter().map(|p| [p.cd, p.cl, p.cm]).collect();
    let held_out_flagged = net_full.into_iter().zip(test.iter().map(|s| cfd_ld(s))).collect();
    let base: Vec<&&Sample> = trainset.iter().filter(|s| s.base).collect();
    let base_inputs: Vec<(&[f64], f64)> = base.iter().map(|s| (s.params.as_slice(), s.aoa_deg)).collect();
    let base_flagged = model.predict(&base_inputs)?.into_iter().zip(base.iter().map(|s| cfd_ld(s))).collect();
    let knn: Vec<[f64; 3]> = test.iter().map(|s| knn_predict(&trainset, s, 5)).collect();
    let ridge = Ridge::fit(&trainset);
    let lin: Vec<[f64; 3]> = test.iter().map(|s| ridge.predict(s)).collect();
    let scores = vec![
        ("network".to_string(), score(&test, &net_pred)),
        ("knn".to_string(), score(&test, &knn)),
        ("ridge".to_string(), score(&test, &lin)),
    ];
    let held_out = (test.iter().map(|s| (*s).clone()).collect(), vec![net_pred, knn, lin]);
    let net_scores = &scores[0].1;
    meta.training = Training {
        optimizer: "Adam".into(),
        lr: o.lr,
        batch: o.batch,
        epochs: o.epochs,
        warmup_epochs: o.warmup,
        schedule: format!("{:?}", o.schedule),
        loss: match (o.log_cd, o.ld_loss > 0.0) {
            (true, false) => "MSE on normalised ln Cd, Cl, Cm".into(),
            (false, _) => "MSE on normalised Cd, Cl, Cm".into(),
            (true, true) => format!("MSE on normalised ln Cd, Cl, Cm + {} x MSE of Cl/Cd over its spread", o.ld_loss),
        },
        seed: o.seed,
        weight_decay: o.weight_decay,
        held_out: "the lockbox (test_shapes)".into(),
        dataset_fnv64: source.fnv64.clone(),
        physics: source.physics.clone(),
        train_rows: trainset.len(),
        test_rows: test.len(),
        seconds,
        lockbox: HeldOutScores {
            r2_cd: net_scores.r2[0],
            r2_cl: net_scores.r2[1],
            r2_cm: net_scores.r2[2],
            ld_error: net_scores.ld_error,
        },
        // Only when on, so models trained before the option existed rebuild byte for byte.
        members_resample: o.resample_shapes.then(|| "bootstrap of the non-base shapes".into()),
    };
    Ok(Trained {
        meta,
        safetensors,
        scores,
        held_out,
        held_out_flagged,
        base_flagged,
        curve,
        rows: (trainset.len(), test.len()),
        test_shapes,
        seconds,
    })
}

/// Cross-validated accuracy: every non-base shape held out once (`train` writes it as
/// `cross-validation.json` beside the model, for scripts to read instead of the report).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct CrossValidation {
    /// Folds trained.
    pub folds: usize,
    /// Rows scored (each held out once).
    pub rows: usize,
    /// Shapes scored.
    pub shapes: usize,
    /// Every shape some fold trained on (the lockbox is never among them).
    pub trained_on: BTreeSet<String>,
    /// Scores of the pooled held-out predictions, as in [`Trained::scores`].
    pub scores: Vec<(String, Scores)>,
    /// The network's "ensemble disagrees" flag on the pooled held-out rows at each spread scale
    /// of [`FLAG_SCALES`] (empty in files from before it).
    #[serde(default)]
    pub flag: Vec<(f64, FlagScore)>,
    /// Wall time of all folds (s).
    pub seconds: f64,
}

impl CrossValidation {
    /// The flag's calibration: of [`CrossValidation::flag`], the scale that best separates the
    /// far-off rows from the rest (the largest F1; the smaller scale of a tie), with its score.
    pub fn flag_choice(&self) -> Option<(f64, FlagScore)> {
        self.flag.iter().copied().fold(None, |best, (k, s)| match best {
            Some((_, b)) if b.f1() >= s.f1() => best,
            _ => Some((k, s)),
        })
    }
}

/// Trains once per fold of [`fold_shapes`] over the samples outside the lockbox, each time
/// holding that fold's shapes out, and scores all held-out predictions together. With ~15
/// held-out shapes a single split's R^2 swings by tenths as one bluff shape moves in or out;
/// pooled over every shape it does not. The lockbox takes no part: no recipe is chosen on it.
pub fn cross_validate(samples: &[Sample], o: &TrainOptions, folds: usize) -> Result<CrossValidation, SurrogateError> {
    if folds < 2 {
        return Err(SurrogateError::Metadata("cross-validation needs at least 2 folds".into()));
    }
    let start = std::time::Instant::now();
    let pool = outside_lockbox(samples);
    let splits = fold_shapes(&pool, folds, o.seed);
    let shapes = splits.iter().map(|f| f.len()).sum();
    let mut rows: Vec<Sample> = Vec::new();
    let mut predictions: Vec<Vec<[f64; 3]>> = Vec::new();
    let mut names: Vec<String> = Vec::new();
    let mut flagged: Vec<(Prediction, f64)> = Vec::new();
    let mut trained_on = BTreeSet::new();
    for test_shapes in splits {
        trained_on.extend(pool.iter().filter(|s| !test_shapes.contains(&s.shape_id)).map(|s| s.shape_id.clone()));
        let t = train_holding_out(&pool, o, test_shapes, &DataSource::default())?;
        flagged.extend(t.held_out_flagged);
        rows.extend(t.held_out.0);
        predictions.resize(t.held_out.1.len(), Vec::new());
        for (all, fold) in predictions.iter_mut().zip(t.held_out.1) {
            all.extend(fold);
        }
        names = t.scores.into_iter().map(|(n, _)| n).collect();
    }
    let refs: Vec<&Sample> = rows.iter().collect();
    Ok(CrossValidation {
        folds,
        rows: rows.len(),
        shapes,
        trained_on,
        scores: names.into_iter().zip(&predictions).map(|(n, p)| (n, score(&refs, p))).collect(),
        flag: FLAG_SCALES.iter().map(|&k| (k, FlagScore::of(flagged.iter().copied(), k))).collect(),
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// `models/surrogate-report.md`; `cv`, if given, adds the cross-validated figures, the ones a
/// recipe is chosen on; the lockbox's come after them.
pub fn report(
    t: &Trained,
    o: &TrainOptions,
    dataset_rows: usize,
    command: &str,
    cv: Option<&CrossValidation>,
) -> String {
    let mut s = format!(
        "# Surrogate report\n\nGenerated by `{command}` from `models/dataset/cfd.csv` ({dataset_rows} rows; the \
         converged ones train). Trained on {} rows, every converged row outside the lockbox; the lockbox ({} shapes, {} \
         rows, chosen once by a hash of the shape id) is never trained on nor used to choose a recipe. Ensemble of {} \
         members{}, hidden {:?}, tanh, batch norm folded; Adam lr {}, weight decay {}, batch {}, {} warm-up epochs, {} \
         epochs, {:?} schedule, seed {}; the network learns {}. Training time: {:.1} s on this machine.\n",
        t.rows.0,
        t.test_shapes.len(),
        t.rows.1,
        o.members,
        if o.resample_shapes { " (each on its own bootstrap draw of the non-base shapes)" } else { "" },
        o.hidden,
        o.lr,
        o.weight_decay,
        o.batch,
        o.warmup,
        o.epochs,
        o.schedule,
        o.seed,
        if o.log_cd { "ln Cd, Cl and Cm" } else { "Cd, Cl and Cm" },
        t.seconds
    );
    if let Some(cv) = cv {
        let _ = writeln!(
            s,
            "\n## Cross-validated accuracy\n\n{} folds by shape over the shapes outside the lockbox, with the same \
             settings: each non-base shape is held out once, and the figures pool the {} held-out rows of all {} such \
             shapes ({:.0} s). These are the figures recipes are compared on.\n",
            cv.folds, cv.rows, cv.shapes, cv.seconds
        );
        scores_tables(&mut s, &cv.scores, "rows of all folds", "Cross-validated L/D error per angle");
    }
    let _ = writeln!(s, "\n## Lockbox accuracy (the shipped model)\n");
    scores_tables(&mut s, &t.scores, "lockbox rows", "Lockbox L/D error per angle");
    if let Some(network) = t.held_out.1.first() {
        let _ = writeln!(
            s,
            "\n### The lockbox's largest misses\n\nThe {LARGEST_MISSES} lockbox rows the network's L/D misses by most: where \
             it errs, shape by shape.\n\n| shape | AoA (deg) | CFD Cd | CFD Cl | CFD L/D | network Cd | network Cl | network \
             L/D |\n|---|---|---|---|---|---|---|---|"
        );
        for (r, p) in largest_misses(&t.held_out.0, network, LARGEST_MISSES) {
            let _ = writeln!(
                s,
                "| {} | {} | {:.4} | {:.4} | {:.2} | {:.4} | {:.4} | {:.2} |",
                r.shape_id,
                r.aoa_deg,
                r.target[0],
                r.target[1],
                cfd_ld(r),
                p[0],
                p[1],
                p[1] / p[0]
            );
        }
    }
    if let (Some(cv), Some(f)) = (cv, &t.meta.flag) {
        flag_section(&mut s, cv, f);
    }
    let _ = writeln!(s, "\n## Learning curve (member 0, MSE of the normalised outputs it learns)\n\n| epoch | train | held out |\n|---|---|---|");
    let n = t.curve.train.len();
    for e in (0..n).filter(|e| e % 10 == 9 || *e == 0 || *e + 1 == n) {
        let _ = writeln!(s, "| {} | {:.5} | {:.5} |", e + 1, t.curve.train[e], t.curve.test[e]);
    }
    s
}

/// `order` cut into the fewest batches of at most `batch` rows, their sizes within one of each
/// other. Not `chunks(batch)`: its last batch can be a handful of rows, whose batch norm divides
/// by the variance of those few and drags the running statistics (which the folded model keeps)
/// after them. 2051 training rows in batches of 128 left 3 in the last: that member ended at
/// 20 times the training loss of a sound one, and the ensemble's lockbox R^2 of Cd went negative.
fn even_batches(order: &[u32], batch: usize) -> impl Iterator<Item = &[u32]> {
    let n = order.len();
    let batches = n.div_ceil(batch.max(1));
    (0..batches).map(move |k| &order[k * n / batches..(k + 1) * n / batches])
}

/// Rows the report's table of largest misses lists.
const LARGEST_MISSES: usize = 12;

/// The `n` rows whose predicted L/D (Cd, Cl, Cm of `predicted`, in the rows' order) is farthest
/// from CFD's, farthest first, each with its prediction.
fn largest_misses<'a>(rows: &'a [Sample], predicted: &'a [[f64; 3]], n: usize) -> Vec<(&'a Sample, &'a [f64; 3])> {
    let miss = |(r, p): &(&Sample, &[f64; 3])| (p[1] / p[0] - cfd_ld(r)).abs();
    let mut all: Vec<(&Sample, &[f64; 3])> = rows.iter().zip(predicted).collect();
    all.sort_by(|a, b| miss(b).total_cmp(&miss(a)));
    all.truncate(n);
    all
}

/// How the "ensemble disagrees" flag was calibrated, and how it does on the lockbox.
fn flag_section(s: &mut String, cv: &CrossValidation, f: &FlagCalibration) {
    let _ = writeln!(
        s,
        "\n## The ensemble's flag\n\nThe page and the optimiser flag a prediction where the members' L/D spread, \
         times a scale, exceeds a tenth of |L/D| (of 1 near zero); a row is far off where the ensemble's L/D misses \
         CFD's by more than that. The scale is chosen on the cross-validation's {} held-out rows (each fold's model \
         never saw them) as the one of the largest F1; the lockbox scores it once.\n\n\
         | spread scale | flagged | flagged and far off | precision | recall | F1 |\n|---|---|---|---|---|---|",
        cv.rows
    );
    for (k, sc) in &cv.flag {
        let chosen = if *k == f.spread_scale { " (chosen)" } else { "" };
        let _ = writeln!(
            s,
            "| {k}{chosen} | {} of {} | {} of {} far off | {:.0} % | {:.0} % | {:.2} |",
            sc.flagged,
            sc.rows,
            sc.flagged_far_off,
            sc.far_off,
            100.0 * sc.precision(),
            100.0 * sc.recall(),
            sc.f1()
        );
    }
    let _ = writeln!(s, "\n| rows (shipped model, scale {}) | rows | far off | flagged | precision | recall |\n|---|---|---|---|---|---|", f.spread_scale);
    for (name, sc) in [
        ("cross-validation (held out, chosen on)", &f.cross_validation),
        ("lockbox (held out)", &f.lockbox),
        ("base shapes (trained on)", &f.base_shapes),
    ] {
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} ({:.0} %) | {:.0} % | {:.0} % |",
            sc.rows,
            sc.far_off,
            sc.flagged,
            100.0 * sc.flagged_share(),
            100.0 * sc.precision(),
            100.0 * sc.recall()
        );
    }
}

/// The accuracy table of `scores` and its per-angle L/D table.
fn scores_tables(s: &mut String, scores: &[(String, Scores)], over: &str, angle_heading: &str) {
    let _ = writeln!(s, "| model | R^2 Cd | R^2 Cl | R^2 Cm | L/D error |\n|---|---|---|---|---|");
    for (name, sc) in scores {
        let _ = writeln!(
            s,
            "| {name} | {:.4} | {:.4} | {:.4} | {:.1} % |",
            sc.r2[0],
            sc.r2[1],
            sc.r2[2],
            100.0 * sc.ld_error
        );
    }
    let _ = writeln!(
        s,
        "\nL/D error = mean |predicted - CFD L/D| / mean |CFD L/D| over the {over}.\n\n### {angle_heading}\n"
    );
    let header: String = scores.iter().map(|(n, _)| format!(" {n} |")).collect();
    let _ = writeln!(s, "| AoA (deg) | rows |{header}\n|---|---|{}", "---|".repeat(scores.len()));
    for (i, (a, _, n)) in scores[0].1.ld_error_by_angle.iter().enumerate() {
        let cells: String = scores
            .iter()
            .map(|(_, sc)| sc.ld_error_by_angle.get(i).map_or(" - |".into(), |e| format!(" {:.1} % |", 100.0 * e.1)))
            .collect();
        let _ = writeln!(s, "| {a} | {n} |{cells}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(shape: &str, base: bool, aoa_deg: f64) -> Sample {
        Sample { shape_id: shape.into(), params: vec![0.0; PARAMS], aoa_deg, target: [0.1, 0.0, 0.0], base }
    }

    #[test]
    fn batches_are_even_and_cover_every_row_once() {
        for (n, batch) in [(2051, 128), (2048, 128), (5, 128), (129, 128), (0, 128)] {
            let order: Vec<u32> = (0..n).collect();
            let sizes: Vec<usize> = even_batches(&order, batch).map(<[u32]>::len).collect();
            assert_eq!(sizes.iter().sum::<usize>(), n as usize, "{n} rows");
            assert_eq!(sizes.len(), (n as usize).div_ceil(batch), "the fewest batches");
            let (lo, hi) = (sizes.iter().min().copied().unwrap_or(0), sizes.iter().max().copied().unwrap_or(0));
            assert!(hi <= batch && hi - lo <= 1, "{n} rows: sizes {lo}..{hi}");
            let joined: Vec<u32> = even_batches(&order, batch).flatten().copied().collect();
            assert_eq!(joined, order);
        }
    }

    #[test]
    fn the_largest_misses_come_farthest_first_with_their_own_predictions() {
        let rows: Vec<Sample> = (0..5)
            .map(|k| Sample { target: [0.1, 0.1 * k as f64, 0.0], ..sample(&format!("s{k}"), false, 5.0) })
            .collect();
        // CFD's L/D is k; the predictions miss by 0, 3, 1, 2 and 0.5.
        let predicted: Vec<[f64; 3]> = [0.0, 4.0, 1.0, 5.0, 3.5].iter().map(|&ld| [0.1, 0.1 * ld, 0.0]).collect();
        let misses = largest_misses(&rows, &predicted, 3);
        let ids: Vec<&str> = misses.iter().map(|(r, _)| r.shape_id.as_str()).collect();
        assert_eq!(ids, ["s1", "s3", "s2"]);
        assert_eq!(misses[0].1, &predicted[1]);
        assert_eq!(largest_misses(&rows, &predicted, 10).len(), 5);
    }

    #[test]
    fn a_bootstrap_draw_keeps_base_shapes_and_whole_shapes() {
        let mut samples = vec![sample("base-a", true, 0.0), sample("base-a", true, 5.0)];
        for s in 0..30 {
            // Shapes with 1, 2 or 3 rows, so a draw that split a shape would show in the counts.
            for a in 0..(s % 3 + 1) {
                samples.push(sample(&format!("s{s}"), false, a as f64));
            }
        }
        let refs: Vec<&Sample> = samples.iter().collect();
        let draws: Vec<Vec<u32>> = (0..3).map(|m| bootstrap_rows(&refs, 1, m)).collect();
        for rows in &draws {
            assert_eq!(rows.iter().filter(|&&i| refs[i as usize].base).count(), 2, "each base row once");
            let mut per_shape: BTreeMap<&str, usize> = BTreeMap::new();
            for &i in rows.iter().filter(|&&i| !refs[i as usize].base) {
                *per_shape.entry(&refs[i as usize].shape_id).or_default() += 1;
            }
            let mut draws_of_shapes = 0;
            for (id, n) in &per_shape {
                let size = refs.iter().filter(|s| s.shape_id == *id).count();
                assert_eq!(n % size, 0, "{id} drawn whole");
                draws_of_shapes += n / size;
            }
            assert_eq!(draws_of_shapes, 30, "as many draws as non-base shapes");
            assert!(per_shape.len() < 30, "with replacement, some shapes are left out");
        }
        assert_ne!(draws[0], draws[1], "members draw differently");
        assert_eq!(draws[2], bootstrap_rows(&refs, 1, 2), "and reproducibly");
    }
}
