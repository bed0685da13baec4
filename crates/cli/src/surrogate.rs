//! `glidewright train` and `glidewright eval`: the neural surrogate.

use std::io::{BufRead as _, Write as _};
use std::path::Path;

use anyhow::{bail, Context, Result};
use glidewright_cfd::dataset;
use glidewright_hull::ShapeSpace;
use glidewright_surrogate::train::{self, Sample, Schedule, TrainOptions};
use glidewright_surrogate::{fnv64, Surrogate};
use serde_json::json;

/// Options of `glidewright train` beyond the paper's defaults.
pub struct TrainArgs<'a> {
    pub data: &'a Path,
    pub out: &'a Path,
    pub epochs: usize,
    pub lr: f64,
    pub schedule: &'a str,
    pub members: usize,
    pub hidden: &'a str,
    pub seed: u64,
    /// "log" (learn ln Cd) or "linear".
    pub cd_scale: &'a str,
    /// "none" or "shapes" (each member on a bootstrap draw of the shapes).
    pub resample: &'a str,
    /// Cross-validation folds for the report (0: none).
    pub folds: usize,
    /// Train on the first this many rows of `cfd.csv` only (None: all).
    pub rows: Option<usize>,
}

impl<'a> TrainArgs<'a> {
    /// `glidewright train`'s defaults (the paper's recipe with cosine decay, learning ln Cd) on
    /// `data`, into `out`.
    pub fn defaults(data: &'a Path, out: &'a Path) -> TrainArgs<'a> {
        TrainArgs { data, out, epochs: 200, lr: 0.1, schedule: "cosine", members: 5, hidden: "64,64,64", seed: 1, cd_scale: "log", resample: "none", folds: 5, rows: None }
    }
}

/// Trains, writes the model and its report into `a.out`, and returns the report.
pub fn train(a: &TrainArgs) -> Result<String> {
    let csv = a.data.join("cfd.csv");
    let mut bytes = std::fs::read(&csv).with_context(|| format!("reading {}", csv.display()))?;
    let mut rows = dataset::read_rows(&csv)?;
    if let Some(n) = a.rows {
        if n > rows.len() {
            bail!("--rows {n}: {} has only {} rows", csv.display(), rows.len());
        }
        // cfd.csv only grows at its end, so its first n rows are the data set as it was then,
        // and the hash of those bytes is the one a model trained on it then recorded.
        rows.truncate(n);
        let end = bytes.iter().enumerate().filter(|(_, b)| **b == b'\n').nth(n).map_or(bytes.len(), |(i, _)| i + 1);
        bytes.truncate(end);
    }
    // Unsettled rows carry their spread as uncertainty; the surrogate learns from settled ones.
    let samples: Vec<Sample> = rows
        .iter()
        .filter(|r| r.converged && r.params.len() == glidewright_hull::PARAMS)
        .map(|r| Sample {
            shape_id: r.shape_id.clone(),
            params: r.params.clone(),
            aoa_deg: r.aoa_deg,
            target: [r.cd, r.cl, r.cm],
            base: r.source == "base",
        })
        .collect();
    let schedule = match a.schedule {
        "constant" => Schedule::Constant,
        "cosine" => Schedule::Cosine,
        other => bail!("--schedule must be constant or cosine, not '{other}'"),
    };
    let log_cd = match a.cd_scale {
        "log" => true,
        "linear" => false,
        other => bail!("--cd-scale must be log or linear, not '{other}'"),
    };
    let resample_shapes = match a.resample {
        "none" => false,
        "shapes" => true,
        other => bail!("--resample must be none or shapes, not '{other}'"),
    };
    let hidden: Vec<usize> = a.hidden.split(',').map(|w| w.trim().parse::<usize>()).collect::<Result<_, _>>().ok().filter(|h: &Vec<usize>| !h.is_empty() && h.iter().all(|&w| w > 0)).with_context(|| format!("--hidden must be comma-separated positive widths, not '{}'", a.hidden))?;
    let opts = TrainOptions {
        hidden,
        epochs: a.epochs,
        lr: a.lr,
        schedule,
        members: a.members,
        seed: a.seed,
        log_cd,
        resample_shapes,
        ..TrainOptions::paper()
    };
    eprintln!("training on {} settled rows of {} ...", samples.len(), rows.len());
    let t = train::train(&samples, &opts, &fnv64(&bytes))?;
    std::fs::create_dir_all(a.out)?;
    std::fs::write(a.out.join("surrogate.safetensors"), &t.safetensors)?;
    std::fs::write(a.out.join("surrogate.json"), &t.json)?;
    let cv = match a.folds {
        0 => None,
        folds => {
            eprintln!("cross-validating over {folds} folds ...");
            Some(train::cross_validate(&samples, &opts, folds, Some(&t))?)
        }
    };
    let mut command = format!(
        "glidewright train --epochs {} --lr {} --schedule {} --members {} --hidden {} --seed {} --cd-scale {} --folds {}",
        a.epochs, a.lr, a.schedule, a.members, a.hidden, a.seed, a.cd_scale, a.folds
    );
    if resample_shapes {
        command += " --resample shapes";
    }
    if let Some(n) = a.rows {
        command += &format!(" --rows {n}");
    }
    let report = train::report(&t, &opts, rows.len(), &command, cv.as_ref());
    std::fs::write(a.out.join("surrogate-report.md"), &report)?;
    Ok(report)
}

/// Loads `surrogate.json` and `surrogate.safetensors` from the folder `model`.
pub fn load(model: &Path) -> Result<Surrogate> {
    let json_path = model.join("surrogate.json");
    let json = std::fs::read_to_string(&json_path).with_context(|| format!("reading {} (train one with `glidewright train`)", json_path.display()))?;
    let weights_path = model.join("surrogate.safetensors");
    let weights = std::fs::read(&weights_path).with_context(|| format!("reading {}", weights_path.display()))?;
    Surrogate::from_bytes(&json, &weights).with_context(|| format!("the surrogate model in {} is unusable", model.display()))
}

/// JSON lines in, JSON lines out; a bad line gets an error line and the stream goes on.
pub fn eval(model: &Path) -> Result<()> {
    let surrogate = load(model)?;
    let space = ShapeSpace::default();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for line in std::io::stdin().lock().lines() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let answer = (|| -> Result<serde_json::Value> {
            let v: serde_json::Value = serde_json::from_str(&line).context("not JSON")?;
            let params: Vec<f64> = serde_json::from_value(v["params"].clone()).context("`params` must be an array of numbers")?;
            let aoa = v["aoa_deg"].as_f64().context("`aoa_deg` must be a number")?;
            let p = surrogate.predict(&[(&params, aoa)])?[0];
            let valid = space.deform(&params).is_ok();
            Ok(json!({"cd": p.cd, "cl": p.cl, "cm": p.cm, "ld": p.ld, "uncertainty": p.ld_std, "valid": valid}))
        })();
        let text = match answer {
            Ok(v) => v.to_string(),
            Err(e) => json!({"error": format!("{e:#}")}).to_string(),
        };
        writeln!(out, "{text}")?;
        out.flush()?;
    }
    Ok(())
}
