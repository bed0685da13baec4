//! `glidewright shapes ...` and `glidewright design ...`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Subcommand;
use glidewright_basefit::{fit_library, FitOptions};
use glidewright_design::DesignRecord;
use glidewright_hull::formats::{self, Units};
use glidewright_hull::{validity, ConvexHull, Library, ShapeSpace, TriMesh};
use serde_json::json;

#[derive(Subcommand)]
pub enum ShapesCommand {
    /// List the base shapes with their fit quality and design vectors.
    List {
        /// Print JSON (an array of objects).
        #[arg(long)]
        json: bool,
    },
    /// Export base shapes as meshes.
    Export {
        /// Shape name (omit with --all).
        name: Option<String>,
        /// Export every base shape as DIR/NAME.stl.
        #[arg(long)]
        all: bool,
        /// Output file (one shape) or folder (--all).
        #[arg(long)]
        out: PathBuf,
        /// Units: mm (files for people, what slicers expect) or m.
        #[arg(long, default_value = "mm")]
        units: String,
        /// Format: stl (binary), stl-ascii or obj.
        #[arg(long, default_value = "stl")]
        format: String,
    },
    /// Random designs in the convex hull (Dirichlet weights over the base shapes).
    Sample {
        /// How many.
        #[arg(long)]
        n: usize,
        /// Random seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Dirichlet concentration (1 = uniform on the simplex).
        #[arg(long, default_value_t = 1.0)]
        alpha: f64,
        /// Folder for ID.stl and ID.json.
        #[arg(long)]
        out: PathBuf,
        /// Units of the STL files: mm (files for people) or m.
        #[arg(long, default_value = "mm")]
        units: String,
    },
    /// A morph between two base shapes (t in [0, 1]) as a design file.
    Morph {
        /// First shape.
        a: String,
        /// Second shape.
        b: String,
        /// Blend: 0 is `a`, 1 is `b`.
        #[arg(long)]
        t: f64,
        /// Output design file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Project a design onto the convex hull of the base shapes (its nearest hull point).
    Project {
        /// Design file in.
        file: PathBuf,
        /// Design file out.
        #[arg(long)]
        out: PathBuf,
    },
    /// An ellipsoid STL (e.g. a sphere for CFD validation): not a design, just a mesh.
    Ellipsoid {
        /// Extent along x (m).
        #[arg(long, default_value_t = 1.1)]
        length: f64,
        /// Extent along y (m).
        #[arg(long, default_value_t = 0.2)]
        width: f64,
        /// Extent along z (m).
        #[arg(long, default_value_t = 0.2)]
        height: f64,
        /// Resolution (10 r stations, 8 r points around).
        #[arg(long, default_value_t = 8)]
        resolution: usize,
        /// Output STL (metres).
        #[arg(long)]
        out: PathBuf,
    },
    /// Fit every base shape's cage parameters to its target; writes the library and report.
    Fit {
        /// Library file to write.
        #[arg(long, default_value = "models/base-shapes.json")]
        out: PathBuf,
        /// Fit report to write.
        #[arg(long, default_value = "models/base-shapes.md")]
        report: PathBuf,
        /// Worker threads.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Fitting rounds.
        #[arg(long, default_value_t = 40)]
        rounds: usize,
    },
}

fn units(s: &str) -> Result<Units> {
    Units::parse(s).with_context(|| format!("--units must be m or mm, not '{s}'"))
}

/// A reader's `--units`: `auto` is `None`, the rule of [`formats::detect_units`].
pub fn units_or_auto(s: &str) -> Result<Option<Units>> {
    match s {
        "auto" => Ok(None),
        _ => Units::parse(s).map(Some).with_context(|| format!("--units must be m, mm or auto, not '{s}'")),
    }
}

pub(crate) fn library() -> Result<Library> {
    Library::shipped().context("the shipped base-shape library is unusable")
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

fn mesh_bytes(mesh: &TriMesh, name: &str, format: &str, units: Units) -> Result<Vec<u8>> {
    Ok(match format {
        "stl" => formats::write_stl_binary(mesh, units),
        "stl-ascii" => formats::write_stl_ascii(mesh, name, units).into_bytes(),
        "obj" => formats::write_obj(mesh, units).into_bytes(),
        other => bail!("--format must be stl, stl-ascii or obj, not '{other}'"),
    })
}

pub fn run(cmd: ShapesCommand) -> Result<()> {
    match cmd {
        ShapesCommand::List { json } => {
            let lib = library()?;
            if json {
                let rows: Vec<_> = lib
                    .shapes
                    .iter()
                    .map(|s| {
                        json!({
                            "name": s.name, "kind": s.kind, "source": s.source,
                            "fit_mean": s.fit_mean, "fit_hausdorff": s.fit_hausdorff,
                            "version": lib.layout_version, "params": s.params,
                        })
                    })
                    .collect();
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else {
                for s in &lib.shapes {
                    println!(
                        "{:<20} {:<8} fit mean {:.2}%  hausdorff {:.2}%",
                        s.name,
                        s.kind,
                        100.0 * s.fit_mean,
                        100.0 * s.fit_hausdorff
                    );
                }
            }
        }
        ShapesCommand::Export { name, all, out, units: u, format } => {
            let lib = library()?;
            let space = ShapeSpace::default();
            let u = units(&u)?;
            let ext = if format == "obj" { "obj" } else { "stl" };
            let chosen: Vec<_> = match (&name, all) {
                (None, true) => lib.shapes.iter().collect(),
                (Some(n), false) => vec![lib.get(n).with_context(|| {
                    let names: Vec<_> = lib.shapes.iter().map(|s| s.name.as_str()).collect();
                    format!("no base shape '{n}'; there are: {}", names.join(", "))
                })?],
                _ => bail!("give a shape NAME or --all"),
            };
            for s in chosen {
                let mesh = space.deform(&s.params).with_context(|| format!("base shape {}", s.name))?;
                let path = if all { out.join(format!("{}.{ext}", s.name)) } else { out.clone() };
                write(&path, &mesh_bytes(&mesh, &s.name, &format, u)?)?;
                println!("{}", path.display());
            }
        }
        ShapesCommand::Sample { n, seed, alpha, out, units: u } => {
            if !ConvexHull::ALPHA_RANGE.contains(&alpha) {
                bail!("--alpha must be in {:?}, not {alpha}", ConvexHull::ALPHA_RANGE);
            }
            let lib = library()?;
            let space = ShapeSpace::default();
            let u = units(&u)?;
            for (i, (params, weights)) in lib.hull().sample(n, alpha, seed).into_iter().enumerate() {
                let id = format!("sample-{seed}-{i:04}");
                let mesh = space.deform(&params).with_context(|| format!("hull sample {id}"))?;
                let mut design = DesignRecord::new(params);
                design.name = Some(id.clone());
                design.source = Some("sample".into());
                design.hull_weights = Some(weights);
                write(&out.join(format!("{id}.json")), design.to_json().as_bytes())?;
                write(&out.join(format!("{id}.stl")), &formats::write_stl_binary(&mesh, u))?;
            }
            println!("{n} designs in {}", out.display());
        }
        ShapesCommand::Morph { a, b, t, out } => {
            if !(0.0..=1.0).contains(&t) {
                bail!("--t must be in [0, 1]");
            }
            let lib = library()?;
            let get = |n: &str| lib.get(n).with_context(|| format!("no base shape '{n}'"));
            let (pa, pb) = (&get(&a)?.params, &get(&b)?.params);
            let params: Vec<f64> = pa.iter().zip(pb).map(|(x, y)| (1.0 - t) * x + t * y).collect();
            ShapeSpace::default().deform(&params).context("the morph's hull")?;
            let mut design = DesignRecord::new(params);
            design.name = Some(format!("{a}-{b}-{t}"));
            design.source = Some("morph".into());
            write(&out, design.to_json().as_bytes())?;
        }
        ShapesCommand::Project { file, out } => {
            let design = read_design(&file)?;
            let p = library()?.hull().project(&design.params);
            let mut projected = design.clone();
            projected.params = p.point;
            projected.hull_weights = Some(p.weights);
            write(&out, projected.to_json().as_bytes())?;
            println!("distance to the hull: {:.6} (design-space metres)", p.distance);
        }
        ShapesCommand::Ellipsoid { length, width, height, resolution, out } => {
            let positive = |x: f64| x.is_finite() && x > 0.0;
            if !(positive(length) && positive(width) && positive(height) && (1..=40).contains(&resolution)) {
                bail!("extents must be positive and --resolution in 1..=40");
            }
            let mesh = glidewright_hull::Ellipsoid { length, width, height, resolution }.mesh();
            write(&out, &formats::write_stl_binary(&mesh, Units::Millimetres))?;
        }
        ShapesCommand::Fit { out, report, threads, rounds } => {
            let space = ShapeSpace::default();
            let start = std::time::Instant::now();
            let opts = FitOptions { rounds, ..Default::default() };
            let lib = fit_library(&space, opts, threads, |line| eprintln!("{line}"));
            let seconds = start.elapsed().as_secs_f64();
            write(&out, serde_json::to_string_pretty(&lib)?.as_bytes())?;
            write(&report, fit_report(&lib, &space, opts, seconds).as_bytes())?;
            eprintln!("wrote {} and {} in {seconds:.0} s", out.display(), report.display());
            if let Some(bad) = lib.shapes.iter().find(|s| s.fit_mean >= 0.02) {
                bail!("{} fits only to {:.2}% of length (bar: 2%)", bad.name, 100.0 * bad.fit_mean);
            }
        }
    }
    Ok(())
}

fn fit_report(lib: &Library, space: &ShapeSpace, opts: FitOptions, seconds: f64) -> String {
    let mut r = String::new();
    let _ = writeln!(r, "# Base shapes: cage fits\n");
    let _ = writeln!(
        r,
        "Generated by `glidewright shapes fit` ({} rounds, Laplacian {:.0e} -> {:.0e}, damping {:.0e}; {seconds:.0} s on this machine). \
         Rest ellipsoid {} vertices; cage {} handles; design-vector layout version {} ({} entries). \
         Distances are symmetric over both surfaces, as a fraction of the 1.1 m length: mean is area-weighted, \
         Hausdorff the largest vertex distance either way (thin fin tips the cage cannot reach dominate it).\n",
        opts.rounds,
        opts.smooth_start,
        opts.smooth_end,
        opts.damping,
        space.rest.positions.len(),
        space.cage.rest.len(),
        lib.layout_version,
        glidewright_hull::PARAMS,
    );
    let _ = writeln!(
        r,
        "| shape | kind | fit mean | Hausdorff | valid | volume (L) | wetted (m^2) | frontal (m^2) | length (m) | span (m) | height (m) |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for s in &lib.shapes {
        let mesh = space.deform_unchecked(&s.params);
        let m = mesh.measures();
        let valid = match validity::check(&mesh) {
            Ok(()) => "yes".to_string(),
            Err(e) => format!("NO: {e}"),
        };
        let _ = writeln!(
            r,
            "| {} | {} | {:.2}% | {:.2}% | {valid} | {:.2} | {:.3} | {:.4} | {:.3} | {:.3} | {:.3} |",
            s.name,
            s.kind,
            100.0 * s.fit_mean,
            100.0 * s.fit_hausdorff,
            1000.0 * m.volume,
            m.wetted_area,
            m.frontal_area,
            m.length,
            m.span,
            m.height
        );
    }
    let _ = writeln!(r, "\n## Sources of the target proportions\n");
    for s in &lib.shapes {
        let _ = writeln!(r, "- **{}**: {}", s.name, s.source);
    }
    r
}

pub(crate) fn read_design(path: &Path) -> Result<DesignRecord> {
    let bytes = crate::read_input(path)?;
    let text = std::str::from_utf8(&bytes).with_context(|| format!("{} is not UTF-8 text", path.display()))?;
    DesignRecord::from_json(text).with_context(|| format!("{} is not a usable design", path.display()))
}

pub fn design(file: &Path, stl: Option<&Path>, obj: Option<&Path>, u: &str, as_json: bool) -> Result<()> {
    let u = units(u)?;
    let design = read_design(file)?;
    let mesh = ShapeSpace::default()
        .deform(&design.params)
        .with_context(|| format!("{} does not make a valid hull", file.display()))?;
    if let Some(p) = stl {
        write(p, &formats::write_stl_binary(&mesh, u))?;
    }
    if let Some(p) = obj {
        write(p, formats::write_obj(&mesh, u).as_bytes())?;
    }
    let m = mesh.measures();
    let inside = library()?.hull().project(&design.params).distance;
    // Whether the default hardware (the optimiser's tube) fits: 0 when it does.
    let tube = glidewright_design::Tube::default();
    let tube_depth = glidewright_design::tube_violation(mesh.positions.as_flattened(), &tube);
    if as_json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "measures": m, "vertices": mesh.positions.len(), "triangles": mesh.triangles.len(),
                "hull_distance": inside, "tube_depth_m": tube_depth,
            }))?
        );
    } else {
        println!(
            "volume {:.3} L, wetted area {:.3} m^2, frontal area {:.4} m^2, length {:.3} m, span {:.3} m, height {:.3} m; distance to the hull {inside:.4}; tube ({} x {} m) {}",
            1000.0 * m.volume,
            m.wetted_area,
            m.frontal_area,
            m.length,
            m.span,
            m.height,
            tube.length,
            tube.diameter,
            if tube_depth == 0.0 { "fits".to_string() } else { format!("cut {tube_depth:.3} m deep (summed over vertices)") }
        );
    }
    Ok(())
}
