//! `glidewright fabricate`: a design's (from its file or a share link) print-ready parts ([`glidewright_fab`]) as STLs in
//! millimetres, `parts.json` and an assembly order, written whole or not at all
//! (`glidewright_lab::refine::write_folder_whole`).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use glidewright_design::{decode_link, LinkedDesign};
use glidewright_fab::{fabricate, FabError, Options, Screw, TubeSpec};
use glidewright_hull::{ConvexHull, ShapeSpace};

use crate::Usage;

/// `glidewright fabricate DESIGN --out DIR`.
#[derive(clap::Args)]
pub struct FabricateArgs {
    /// Design file (JSON with `version` and `params`); or give `--link`.
    #[arg(required_unless_present = "link", conflicts_with = "link")]
    design: Option<PathBuf>,
    /// A share link instead of a file: the page's address, or just its `#g1...` part.
    #[arg(long)]
    link: Option<String>,
    /// Folder for the parts (created; must not hold anything yet).
    #[arg(long)]
    out: PathBuf,
    /// Shell thickness (mm).
    #[arg(long, default_value_t = 2.5)]
    wall: f64,
    /// Print bed, XxYxZ (mm).
    #[arg(long, default_value = "256x256x256")]
    bed: String,
    /// Hardware tube length (mm).
    #[arg(long, default_value_t = 800.0)]
    tube_length: f64,
    /// Hardware tube outer diameter (mm).
    #[arg(long, default_value_t = 110.0)]
    tube_diameter: f64,
    /// Room left around the tube by every part (mm).
    #[arg(long, default_value_t = 0.5)]
    clearance: f64,
    /// Screws across the seam: m2, m2.5, m3 or m4.
    #[arg(long, default_value = "m3")]
    screw: String,
    /// Saddles along the tube at least this often (mm).
    #[arg(long, default_value_t = 200.0)]
    rib_spacing: f64,
    /// Mesh size of the shell's inner surface (mm): finer follows the hull's curvature closer,
    /// coarser is faster; the wall's thickness does not depend on it.
    #[arg(long, default_value_t = Options::default().resolution)]
    resolution: f64,
}

fn parse_bed(text: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = text
        .split(['x', 'X'])
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| Usage(format!("--bed must be three lengths in mm like 256x256x256, not '{text}'")))?;
    match v.as_slice() {
        [x, y, z] => Ok([*x, *y, *z]),
        _ => Err(Usage(format!("--bed must be three lengths in mm like 256x256x256, not '{text}'")).into()),
    }
}

/// Makes the parts, then writes them as one folder.
pub fn run(a: &FabricateArgs) -> Result<()> {
    let screw = Screw::by_name(&a.screw)
        .ok_or_else(|| Usage(format!("--screw must be one of m2, m2.5, m3, m4, not '{}'", a.screw)))?;
    let options = Options {
        wall: a.wall,
        bed: parse_bed(&a.bed)?,
        tube: TubeSpec { length: a.tube_length, diameter: a.tube_diameter, clearance: a.clearance },
        screw,
        rib_spacing: a.rib_spacing,
        resolution: a.resolution,
    };
    if a.out.exists() && std::fs::read_dir(&a.out).map(|mut d| d.next().is_some()).unwrap_or(true) {
        bail!(Usage(format!(
            "--out {}: the folder exists and is not empty (name a new or empty one)",
            a.out.display()
        )));
    }
    let (params, source) = design_params(a)?;
    let hull = ShapeSpace::default().deform(&params).with_context(|| format!("{source} does not make a valid hull"))?;
    let kit = fabricate(&hull, &options).map_err(|e| match e {
        // Named by the flag that set it.
        FabError::Option { option, .. } => Usage(format!("{}: {e}", option.flag())),
        e => Usage(format!("{source}: {e}")),
    })?;

    let files = kit.files();
    glidewright_lab::refine::write_folder_whole(&a.out, &files)
        .with_context(|| format!("writing the parts to {}", a.out.display()))?;
    let r = kit.report();
    println!(
        "{} parts in {} ({:.0} g PLA, {:.0} g PETG): {} saddles, {} bosses ({} screws {}), {} dowels, {} flood and {} vent holes",
        r.parts.len(),
        a.out.display(),
        r.total_mass_g.0,
        r.total_mass_g.1,
        r.saddles.len(),
        r.screws.0,
        r.screws.0,
        r.screws.1,
        r.dowels,
        r.shell_holes.0,
        r.shell_holes.1
    );
    Ok(())
}

/// The design vector from the file or the share link, and what to call it in messages.
fn design_params(a: &FabricateArgs) -> Result<(Vec<f64>, String)> {
    match (&a.design, &a.link) {
        (Some(file), _) => Ok((crate::shapes::read_design(file)?.params, file.display().to_string())),
        (None, Some(link)) => {
            let library = crate::shapes::library()?;
            let fragment = link.split_once('#').map_or(link.as_str(), |(_, f)| f);
            let decoded = decode_link(fragment, library.shapes.len()).map_err(|e| Usage(format!("--link: {e}")))?;
            let params = match decoded.design {
                LinkedDesign::Params(p) => p,
                LinkedDesign::Weights(w) => {
                    if !ConvexHull::are_weights(&w, library.shapes.len()) {
                        bail!(Usage(format!("--link: a design needs {} non-negative weights", library.shapes.len())));
                    }
                    library.hull().point(&w)
                }
            };
            Ok((params, "the linked design".into()))
        }
        (None, None) => Err(Usage("give a design file or --link".into()).into()),
    }
}
