//! `glidewright acquire`: queue the hulls the surrogate is least sure of at the front of the
//! data set's manifest (the scoring is `glidewright_design::acquire`; this is the pool, the
//! manifest and the printout). `scripts/campaign` calls it every `ACQUIRE_EVERY` jobs.

use std::collections::BTreeSet;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use glidewright_cfd::runner::{Front, Manifest, ShapeJob};
use glidewright_cfd::table::read_rows_if_present;
use glidewright_design::acquire::{acquire, Candidate};
use glidewright_design::{DesignSpace, Objective, OptimizeOptions, Optimizer};
use glidewright_hull::{Library, ShapeSpace};

/// Source of the jobs the acquisition adds (morphs already in the manifest keep theirs).
pub const SOURCE: &str = "acquired";

/// Options of `glidewright acquire`.
#[derive(clap::Args)]
pub struct AcquireArgs {
    /// The data set (its manifest.json and cfd.csv).
    #[arg(long, default_value = "models/dataset")]
    data: PathBuf,
    /// Folder of the surrogate that scores the candidates (a fresh one: `train --out DIR`).
    #[arg(long, default_value = "models")]
    model: PathBuf,
    /// Hulls to queue.
    #[arg(long, default_value_t = 12)]
    count: usize,
    /// Angles (deg) each queued hull is simulated at, comma-separated: between the campaign's
    /// seven, so the AoA axis is not a 7-point grid, and where designs glide.
    #[arg(long, allow_hyphen_values = true, default_value = "2,7,12,20")]
    angles: String,
    /// Dirichlet samples of the hull in the pool, besides every morph.
    #[arg(long, default_value_t = 3000)]
    samples: usize,
    /// Seed of the samples (a fresh seed each call draws a fresh pool; the campaign passes
    /// its data set's row count).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Add the optimiser's path (its best design after each generation) at these angles to
    /// the pool: where the optimiser goes is where the page needs the model right.
    #[arg(long, allow_hyphen_values = true, default_value = "4,9")]
    path_angles: String,
    /// Print the picks; change nothing.
    #[arg(long)]
    dry_run: bool,
}

fn angles(list: &str, what: &str) -> Result<Vec<f64>> {
    let a: Vec<f64> = list
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{what} must be comma-separated degrees, not '{list}'"))?;
    let (lo, hi) = glidewright_surrogate::AOA_RANGE_DEG;
    if let Some(bad) = a.iter().find(|a| !(lo..=hi).contains(*a)) {
        bail!("{what}: {bad} deg is outside the model's {lo}..{hi}");
    }
    Ok(a)
}

pub fn run(a: &AcquireArgs) -> Result<()> {
    let probe = angles(&a.angles, "--angles")?;
    if probe.is_empty() {
        bail!("--angles needs at least one angle");
    }
    let path_angles = angles(&a.path_angles, "--path-angles")?;
    let surrogate = crate::surrogate::load(&a.model)?;
    let library = Library::shipped()?;
    let hull = library.hull();
    let space = ShapeSpace::default();
    let manifest_path = a.data.join("manifest.json");
    let mut manifest = Manifest::from_json(
        &std::fs::read_to_string(&manifest_path).with_context(|| format!("reading {}", manifest_path.display()))?,
    )?;
    let rows = read_rows_if_present(&a.data.join("cfd.csv"))?;

    // Known: every shape with a row, and every acquired job still waiting (an earlier batch).
    let done: BTreeSet<&str> = rows.iter().map(|r| r.shape_id.as_str()).collect();
    let mut known: Vec<Vec<f64>> = Vec::new();
    let mut seen = BTreeSet::new();
    for r in &rows {
        if seen.insert(r.shape_id.as_str()) {
            known.push(r.params.clone());
        }
    }
    known.extend(
        manifest
            .shapes
            .iter()
            .filter(|j| j.source == SOURCE && !done.contains(j.id.as_str()))
            .filter_map(|j| j.params.clone()),
    );

    // The pool: every morph not yet simulated (under the campaign's ids), fresh samples, paths.
    let mut pool: Vec<Candidate> = hull
        .morph_ids()
        .into_iter()
        .map(|(i, j, k)| Candidate {
            id: format!("morph-{}-{}-{k}", library.shapes[i].name, library.shapes[j].name),
            source: "morph".into(),
            params: hull.morph(i, j, k),
        })
        .filter(|c| !done.contains(c.id.as_str()))
        .collect();
    pool.extend(hull.sample(a.samples, 1.0, a.seed).into_iter().enumerate().map(|(i, (p, _))| Candidate {
        id: format!("acquired-s{}-{i}", a.seed),
        source: SOURCE.into(),
        params: p,
    }));
    let design = DesignSpace::new(ShapeSpace::default(), &library);
    let tag = &surrogate.meta.weights_fnv64[..8.min(surrogate.meta.weights_fnv64.len())];
    for &aoa in &path_angles {
        let mut o = Optimizer::new(
            &design,
            &surrogate,
            Objective::Aoa(aoa),
            OptimizeOptions { seed: a.seed, ..OptimizeOptions::default() },
        )?;
        let mut last: Option<Vec<f64>> = None;
        while let Some(g) = o.step()? {
            if last.as_ref() != Some(&g.best_params) {
                pool.push(Candidate {
                    id: format!("acquired-p{tag}-a{aoa}-g{}", pool.len()),
                    source: SOURCE.into(),
                    params: g.best_params.clone(),
                });
                last = Some(g.best_params);
            }
        }
    }
    // Stored as the campaign stores design vectors, so the runner simulates what was scored.
    for c in &mut pool {
        c.params = glidewright_cfd::campaign::stored(std::mem::take(&mut c.params));
    }
    eprintln!("acquire: {} candidates, {} known designs, probing at {probe:?} deg", pool.len(), known.len());
    let picks = acquire(&surrogate, &pool, &known, &probe, a.count, |c| space.deform(&c.params).is_ok())?;
    for p in &picks {
        println!("{}\t{}\tspread {:.3}\tdistance {:.4}", p.candidate.id, p.candidate.source, p.spread, p.distance);
    }
    if a.dry_run || picks.is_empty() {
        return Ok(());
    }
    // At the front, behind any refine designs still waiting (their verification comes first);
    // a morph the campaign had queued farther back moves up with its angles.
    let picked = picks
        .iter()
        .map(|p| ShapeJob {
            id: p.candidate.id.clone(),
            source: p.candidate.source.clone(),
            params: Some(p.candidate.params.clone()),
            stl: None,
            angles: Some(probe.clone()),
        })
        .collect();
    manifest.queue_front(picked, Front::AfterDesigns);
    manifest.check()?;
    glidewright_lab::refine::write_whole(&manifest_path, serde_json::to_string_pretty(&manifest)?.as_bytes())?;
    eprintln!(
        "acquire: {} hulls queued at the front of {} (restart the campaign to run them: it does so itself)",
        picks.len(),
        manifest_path.display()
    );
    Ok(())
}
