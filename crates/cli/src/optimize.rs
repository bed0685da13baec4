//! `glidewright optimize` and `glidewright sweep`: CMA-ES over the convex hull on the
//! surrogate, written out as design files.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use glidewright_design::{
    optimize, DesignRecord, DesignSpace, ModelStamp, Objective, OptimizeOptions, OptimizerStamp, Optimum, Predicted,
    Tube,
};
use glidewright_hull::{formats, Library, ShapeSpace};
use glidewright_surrogate::Surrogate;
use serde_json::{json, Value};

/// Options shared by `optimize` and `sweep`.
#[derive(clap::Args)]
pub struct SearchArgs {
    /// Seed (run k uses seed + k).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Runs besides the one from the mean shape, each from a screened base shape; they race,
    /// the better half going on after each round.
    #[arg(long, default_value_t = OptimizeOptions::default().restarts)]
    restarts: usize,
    /// Surrogate evaluations per optimisation, the polish's quarter included.
    #[arg(long, default_value_t = OptimizeOptions::default().max_evals)]
    evals: usize,
    /// The internal tube the hull must hold: LENGTHxDIAMETER in metres, or `none`.
    #[arg(long, default_value = "0.8x0.11")]
    tube: String,
    /// Folder of the surrogate.
    #[arg(long, default_value = "models")]
    pub(crate) model: PathBuf,
    /// Population of the first CMA-ES run (default: 4 + 3 ln n).
    #[arg(long)]
    population: Option<usize>,
    /// A run ends when its best L/D moves less than this over its recent generations.
    #[arg(long, default_value_t = OptimizeOptions::default().tol_ld)]
    tol_ld: f64,
    /// Initial CMA-ES step of the barycentric logits.
    #[arg(long, default_value_t = OptimizeOptions::default().sigma0)]
    sigma0: f64,
    /// Standard deviations of the ensemble by which the objective doubts the model (0
    /// trusts its mean).
    #[arg(long, default_value_t = OptimizeOptions::default().caution)]
    caution: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Options of `glidewright optimize`.
#[derive(clap::Args)]
pub struct OptimizeArgs {
    /// Maximise L/D at this AoA (deg).
    #[arg(long, allow_hyphen_values = true, conflicts_with_all = ["free_aoa", "band"])]
    aoa: Option<f64>,
    /// Maximise L/D over shape and AoA together, the AoA in MIN:MAX (deg).
    #[arg(long, allow_hyphen_values = true)]
    free_aoa: Option<String>,
    /// Maximise L/D averaged over five angles in MIN:MAX (deg): a robust design.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "free_aoa")]
    band: Option<String>,
    /// Write the design file here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write the hull as a binary STL in millimetres (ready for a slicer) here.
    #[arg(long)]
    stl: Option<PathBuf>,
    #[command(flatten)]
    search: SearchArgs,
}

/// Options of `glidewright sweep`.
#[derive(clap::Args)]
pub struct SweepArgs {
    /// Angles as MIN:MAX:STEP (deg).
    #[arg(long, allow_hyphen_values = true, default_value = "-30:30:3")]
    aoa: String,
    /// Write one design file per angle here (aoa_+09.json, ...).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write all the optima as one JSON array here (the designer's efficiency curve reads
    /// `models/optima.json`, written this way with the shipped model).
    #[arg(long)]
    optima: Option<PathBuf>,
    #[command(flatten)]
    search: SearchArgs,
}

fn parse_tube(text: &str) -> Result<Option<Tube>> {
    if text == "none" {
        return Ok(None);
    }
    let parsed =
        text.split_once('x').and_then(|(l, d)| Some((l.trim().parse::<f64>().ok()?, d.trim().parse::<f64>().ok()?)));
    match parsed {
        Some((length, diameter)) if length > 0.0 && diameter > 0.0 && length.is_finite() && diameter.is_finite() => {
            Ok(Some(Tube { length, diameter, ..Tube::default() }))
        }
        _ => bail!("--tube must be LENGTHxDIAMETER in metres (e.g. 0.8x0.11) or `none`, not '{text}'"),
    }
}

/// `MIN:MAX` or `MIN:MAX:STEP` as numbers.
fn parse_range(text: &str, parts: usize, name: &str) -> Result<Vec<f64>> {
    let v: Vec<f64> =
        text.split(':').map(|s| s.trim().parse::<f64>()).collect::<Result<_, _>>().ok().unwrap_or_default();
    if v.len() != parts || v.iter().any(|x| !x.is_finite()) || v[0] > v[1] || (parts == 3 && v[2] <= 0.0) {
        let form = if parts == 3 { "MIN:MAX:STEP" } else { "MIN:MAX" };
        bail!("{name} must be {form} in degrees with MIN <= MAX, not '{text}'");
    }
    Ok(v)
}

/// The most angles one sweep runs (one optimisation each).
const MAX_SWEEP_ANGLES: usize = 1000;

pub(crate) struct Search {
    pub(crate) design: DesignSpace,
    pub(crate) surrogate: Surrogate,
    pub(crate) options: OptimizeOptions,
}

pub(crate) fn search(a: &SearchArgs) -> Result<Search> {
    let surrogate = crate::surrogate::load(&a.model)?;
    let library = Library::shipped()?;
    let options = OptimizeOptions {
        seed: a.seed,
        restarts: a.restarts,
        max_evals: a.evals,
        tube: parse_tube(&a.tube)?,
        caution: a.caution,
        sigma0: a.sigma0,
        population: a.population,
        tol_ld: a.tol_ld,
        ..OptimizeOptions::default()
    };
    options.check().map_err(|e| crate::usage(e.to_string()))?;
    Ok(Search { design: DesignSpace::new(ShapeSpace::default(), &library), surrogate, options })
}

/// The design file of an optimum: the design vector with the AoA, the prediction, and where
/// it came from.
pub(crate) fn design_file(o: &Optimum, objective: &Objective, s: &Search) -> DesignRecord {
    let mut d = DesignRecord::new(o.params.clone());
    d.name = Some(format!("optimum at {:.1} deg", o.aoa_deg));
    d.aoa_deg = Some(o.aoa_deg);
    d.predicted = Some(Predicted::from(&o.prediction));
    let training = &s.surrogate.meta.training;
    d.model = Some(ModelStamp {
        weights_fnv64: s.surrogate.meta.weights_fnv64.clone(),
        dataset_fnv64: Some(training.dataset_fnv64.clone()).filter(|h| !h.is_empty()),
        members_resample: training.members_resample.clone(),
    });
    d.optimizer = Some(OptimizerStamp { objective: *objective, options: s.options.clone(), evals: o.evals });
    d
}

fn result_json(o: &Optimum, seconds: f64) -> Value {
    let p = o.prediction;
    json!({
        "aoa_deg": o.aoa_deg, "ld": p.ld, "cd": p.cd, "cl": p.cl, "cm": p.cm, "ld_std": p.ld_std,
        "confident": o.confident, "objective": o.objective, "evals": o.evals, "generations": o.generations,
        "seconds": seconds, "runs": o.runs, "weights": o.weights, "params": o.params,
    })
}

fn write_design(path: &Path, d: &DesignRecord) -> Result<()> {
    std::fs::write(path, d.to_json()).with_context(|| format!("writing {}", path.display()))
}

pub fn run_optimize(a: &OptimizeArgs) -> Result<()> {
    let objective = match (&a.aoa, &a.free_aoa, &a.band) {
        (Some(x), None, None) => Objective::Aoa(*x),
        (None, Some(r), None) => {
            let v = parse_range(r, 2, "--free-aoa")?;
            Objective::FreeAoa { min: v[0], max: v[1] }
        }
        (None, None, Some(r)) => {
            let v = parse_range(r, 2, "--band")?;
            Objective::Band { min: v[0], max: v[1] }
        }
        _ => bail!("give one of --aoa X, --free-aoa MIN:MAX or --band MIN:MAX"),
    };
    for path in a.out.iter().chain(&a.stl) {
        crate::check_out_file(path)?;
    }
    let s = search(&a.search)?;
    let t0 = Instant::now();
    let o = optimize(&s.design, &s.surrogate, objective, s.options.clone())?;
    let seconds = t0.elapsed().as_secs_f64();
    let d = design_file(&o, &objective, &s);
    if let Some(path) = &a.out {
        write_design(path, &d)?;
    }
    if let Some(path) = &a.stl {
        let mesh = s.design.shape_space().deform(&o.params)?;
        std::fs::write(path, formats::write_stl_binary(&mesh, formats::Units::Millimetres))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if a.search.json {
        println!("{}", result_json(&o, seconds));
    } else {
        println!(
            "L/D {:.3} +- {:.3} at {:.2} deg (Cd {:.4}, Cl {:.4}){}; {} evaluations in {:.3} s",
            o.prediction.ld,
            o.prediction.ld_std,
            o.aoa_deg,
            o.prediction.cd,
            o.prediction.cl,
            if o.confident { "" } else { ", the ensemble DISAGREES: extrapolating" },
            o.evals,
            seconds
        );
    }
    Ok(())
}

pub fn run_sweep(a: &SweepArgs) -> Result<()> {
    let r = parse_range(&a.aoa, 3, "--aoa")?;
    if let Some(path) = &a.optima {
        crate::check_out_file(path)?;
    }
    let s = search(&a.search)?;
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let steps = ((r[1] - r[0]) / r[2] + 1e-9).floor();
    if steps >= MAX_SWEEP_ANGLES as f64 {
        return Err(crate::usage(format!(
            "--aoa {} asks for {steps:.0} angles; a sweep runs at most {MAX_SWEEP_ANGLES}",
            a.aoa
        )));
    }
    let steps = steps as usize;
    if !a.search.json {
        println!("| AoA (deg) | cautious L/D (objective) | L/D | Cd | Cl | L/D spread | evals | s |\n|---|---|---|---|---|---|---|---|");
    }
    let mut optima = Vec::new();
    for k in 0..=steps {
        let aoa = r[0] + k as f64 * r[2];
        let objective = Objective::Aoa(aoa);
        let t0 = Instant::now();
        let o = optimize(&s.design, &s.surrogate, objective, s.options.clone())?;
        let seconds = t0.elapsed().as_secs_f64();
        if let Some(dir) = &a.out {
            write_design(&dir.join(format!("aoa_{aoa:+06.2}.json")), &design_file(&o, &objective, &s))?;
        }
        if a.search.json {
            println!("{}", result_json(&o, seconds));
        } else {
            let p = o.prediction;
            println!(
                "| {aoa:.1} | {:.3} | {:.3} | {:.4} | {:.4} | {:.3} | {} | {seconds:.2} |",
                o.objective, p.ld, p.cd, p.cl, p.ld_std, o.evals
            );
        }
        if a.optima.is_some() {
            optima.push(result_json(&o, seconds));
        }
    }
    if let Some(path) = &a.optima {
        let m = &s.surrogate.meta;
        let doc = json!({
            "command": format!("glidewright sweep --aoa {} --optima {}", a.aoa, path.display()),
            "model": {"weights_fnv64": m.weights_fnv64, "dataset_fnv64": m.training.dataset_fnv64},
            "optima": optima,
        });
        std::fs::write(path, serde_json::to_string_pretty(&doc)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
