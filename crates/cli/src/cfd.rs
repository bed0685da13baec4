//! `glidewright cfd ...`: OpenFOAM runs.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use glidewright_cfd::campaign::{self, CampaignOptions, DATASET_LEVEL};
use glidewright_cfd::case::{CaseRequest, CaseSettings, Pipeline, Turbulence};
use glidewright_cfd::keep::KeptCases;
use glidewright_cfd::runner::{self, Manifest, RunOptions};
use glidewright_cfd::wedge::WedgeModel;
use glidewright_cfd::{dataset, mesh_study, run_hull, table, Flow, HullRun, MeshLevel};
use glidewright_hull::formats;
use glidewright_hull::TriMesh;
use glidewright_hull::{ConvexHull, Library, ShapeSpace};
use glidewright_lab::refine::optimum_id;
use serde_json::json;

/// What `cfd run --json` prints: the run and the STL it was made from.
#[derive(serde::Serialize, serde::Deserialize)]
struct StlRun {
    stl: String,
    #[serde(flatten)]
    run: HullRun,
}

/// Fluid, mesh and solver settings shared by every CFD command.
#[derive(Args, Clone)]
pub struct PhysicsArgs {
    /// Freestream speed (m/s).
    #[arg(long, default_value_t = Flow::default().speed)]
    pub speed: f64,
    /// Density (kg/m^3).
    #[arg(long, default_value_t = Flow::default().rho)]
    pub rho: f64,
    /// Kinematic viscosity (m^2/s).
    #[arg(long, default_value_t = Flow::default().nu)]
    pub nu: f64,
    /// Physics: kOmegaSST (default; wall functions), kOmegaSSTLM (Langtry-Menter transition; wants
    /// `--level wall`) or laminar.
    #[arg(long, default_value = "kOmegaSST")]
    pub turbulence: String,
    /// simpleFoam iterations per angle at most (each stops once its coefficients settle);
    /// default 300, 3000 for kOmegaSSTLM.
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Freestream turbulence intensity (fraction of the speed); default 0.005 (the data set's),
    /// 0.001 for kOmegaSSTLM, where it decides the transition (docs/cfd.md says why).
    #[arg(long)]
    pub tu: Option<f64>,
    /// The pipeline's version: 2 (the default: the cells renumbered before solving) or 1
    /// (snappyHexMesh's cell order, as the data set's first rows were made); docs/cfd.md,
    /// "Pipeline versions".
    #[arg(long, default_value_t = Pipeline::default(), value_parser = parse_pipeline)]
    pub pipeline: Pipeline,
}

/// `--keep DIR`, on every command that solves cases for people to open.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct KeepArgs {
    /// Keep each solved angle as an OpenFOAM case of its own in DIR/{hull}/{aoa}deg, {hull} the
    /// STL's, shape's or design file's name (mesh, settled fields, logs, a case.foam for
    /// ParaView, an Allrun that reruns it); DIR must be new or empty.
    #[arg(long, value_name = "DIR")]
    pub keep: Option<PathBuf>,
}

impl KeepArgs {
    /// The folder taken for kept cases, if one was asked for: refused before any work when it
    /// exists and is not empty.
    pub fn take(&self) -> Result<Option<KeptCases>> {
        Ok(self.keep.as_deref().map(KeptCases::new).transpose()?)
    }
}

impl PhysicsArgs {
    /// The validated request every case of a command is made from.
    pub fn request(&self) -> Result<CaseRequest> {
        let turbulence = self.model()?;
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !(positive(self.speed) && positive(self.rho) && positive(self.nu)) {
            bail!("--speed, --rho and --nu must be positive");
        }
        let iterations = self.iterations_for(turbulence);
        if iterations < 20 {
            bail!("--iterations must be at least 20");
        }
        if let Some(tu) = self.tu {
            if !(tu.is_finite() && (0.0..=0.2).contains(&tu)) {
                bail!("--tu must be a fraction in [0, 0.2], not {tu}");
            }
        }
        let flow = Flow { rho: self.rho, nu: self.nu, speed: self.speed };
        Ok(CaseRequest { flow, turbulence, iterations, inlet_tu: self.tu, pipeline: self.pipeline })
    }

    /// Case settings for `hull` at `level` (reference quantities from the hull).
    pub fn settings(&self, hull: &TriMesh, level: MeshLevel) -> Result<CaseSettings> {
        Ok(self.request()?.settings(hull, level))
    }

    /// The physics model named by `--turbulence`.
    pub fn model(&self) -> Result<Turbulence> {
        parse_model(&self.turbulence)
    }

    /// `--iterations`, or the model's default.
    pub fn iterations_for(&self, model: Turbulence) -> usize {
        self.iterations.unwrap_or(model.default_iterations())
    }
}

/// The physics model called `name` (`--turbulence`).
pub fn parse_model(name: &str) -> Result<Turbulence> {
    Turbulence::by_name(name).with_context(|| {
        let names: Vec<&str> = Turbulence::ALL.iter().map(|t| t.name()).collect();
        format!("--turbulence must be one of {}, not '{name}'", names.join(", "))
    })
}

/// `--pipeline N`.
pub fn parse_pipeline(n: &str) -> Result<Pipeline, String> {
    n.trim().parse::<u32>().map_err(|_| format!("a pipeline is a number, not '{n}'"))?.try_into()
}

pub fn parse_level(level: &str) -> Result<MeshLevel> {
    MeshLevel::by_name(level).with_context(|| {
        let names: Vec<&str> = MeshLevel::ALL.iter().map(|l| l.name).collect();
        format!("--level must be one of {}, not '{level}'", names.join(", "))
    })
}

pub fn parse_angles(aoa: &str) -> Result<Vec<f64>> {
    aoa.split(',')
        .map(|a| a.trim().parse::<f64>().ok().filter(|v| v.is_finite() && v.abs() <= 90.0))
        .collect::<Option<_>>()
        .with_context(|| format!("--aoa must be degrees in [-90, 90], comma-separated, not '{aoa}'"))
}

#[derive(Subcommand)]
pub enum CfdCommand {
    /// Coefficients of one hull mesh at one or more angles of attack.
    Run {
        /// Closed hull STL.
        #[arg(long)]
        stl: PathBuf,
        /// Units of the STL: m, mm, or auto (the unit its header states; else millimetres; else
        /// metres where millimetres would make it under 1 cm).
        #[arg(long, default_value = "auto")]
        units: String,
        /// Angles of attack in degrees, comma-separated.
        #[arg(long, allow_hyphen_values = true, default_value = "0")]
        aoa: String,
        #[command(flatten)]
        physics: PhysicsArgs,
        /// Reference length (m); default the hull's length.
        #[arg(long)]
        length: Option<f64>,
        /// Reference area (m^2); default volume^(2/3).
        #[arg(long)]
        ref_area: Option<f64>,
        /// Mesh level: coarse, medium, fine, fine-edge, xfine, or wall (fine with prism layers to
        /// y+ ~ 1, for kOmegaSSTLM and wall-resolved laminar runs).
        #[arg(long, default_value = "medium")]
        level: String,
        /// Mesh the whole domain instead of half of it with a symmetry plane.
        #[arg(long)]
        full_domain: bool,
        /// Start each angle after the first from the last settled angle's fields (the
        /// freestream turned) instead of the uniform freestream.
        #[arg(long)]
        warm_start: bool,
        /// The working case folder (default: a temporary folder, removed after); it ends with
        /// the last angle's solve. `--keep` keeps every angle.
        #[arg(long)]
        case_dir: Option<PathBuf>,
        #[command(flatten)]
        keep: KeepArgs,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Two runs of each hull side by side (`cfd run --json` output, base then new): iterations
    /// and coefficients per angle, as markdown. What a change of settings (`--warm-start`, a
    /// mesh level, a model) costs and changes.
    Compare {
        /// Pairs of runs: BASE NEW [BASE NEW ...].
        #[arg(required = true, num_args = 2..)]
        runs: Vec<PathBuf>,
        /// What to call the two sides.
        #[arg(long, default_value = "base,new")]
        names: String,
    },
    /// Mesh study: base shapes at several mesh levels and angles, with each level's deviation
    /// from the finest.
    MeshStudy {
        /// Base shapes, comma-separated.
        #[arg(long, default_value = "myring_torpedo,seaglider,blended_wing_body")]
        shapes: String,
        /// Mesh levels, coarsest first; the last is the reference.
        #[arg(long, default_value = "medium,fine,xfine")]
        levels: String,
        /// Angles of attack in degrees, comma-separated.
        #[arg(long, allow_hyphen_values = true, default_value = "0,10")]
        aoa: String,
        #[command(flatten)]
        physics: PhysicsArgs,
        /// Parallel cases (each one OpenFOAM process on one core).
        #[arg(long, default_value_t = default_workers())]
        workers: usize,
        /// Write every result as JSON here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Only print the table of an earlier study's JSON (its --out file).
        #[arg(long)]
        table_from: Option<PathBuf>,
    },
    /// The transition study (docs/cfd.md): hulls at several angles in three physics (SST at the
    /// data-set level, kOmegaSSTLM and laminar at the wall-resolved level); resumable, one JSON
    /// line per finished angle in OUT, the table written to TABLE after every run.
    TransitionStudy {
        /// Hulls, comma-separated: base shape names, `sample:SEED` (a Dirichlet hull sample) or
        /// `optimum:DEG` (the verified optimum of models/optima.json at that angle).
        #[arg(long, default_value = "seaglider,slocum_glider,flying_wing,sample:1,optimum:9")]
        hulls: String,
        /// Angles of attack in degrees, comma-separated.
        #[arg(long, allow_hyphen_values = true, default_value = "0,5,10")]
        aoa: String,
        /// Physics to run, comma-separated (of sst, sstlm, sstlm-tu1: the transition model at 1 %
        /// freestream turbulence, laminar).
        #[arg(long, default_value = "sst,sstlm,laminar,sstlm-tu1")]
        physics: String,
        /// Record file (JSON lines; appended to, its records are not rerun).
        #[arg(long, default_value = "docs/data/transition.jsonl")]
        out: PathBuf,
        /// The table (markdown), rewritten from all of OUT's records.
        #[arg(long, default_value = "docs/data/transition.md")]
        table: PathBuf,
        /// Case folders.
        #[arg(long, default_value = "target/transition-cases")]
        work: PathBuf,
        /// Hulls whose cases (mesh and settled fields, with a .foam file) are kept in WORK.
        #[arg(long, default_value = "")]
        keep: String,
        /// Parallel jobs (one core each).
        #[arg(long, default_value_t = default_workers())]
        workers: usize,
        /// Only rewrite the table from OUT.
        #[arg(long)]
        table_only: bool,
    },
    /// Run a manifest of (shape, angle) jobs: resumable (rerun the same command after a kill),
    /// one OpenFOAM case per worker, rows appended to OUT/cfd.csv and OUT/failures.csv.
    Batch {
        /// Manifest (JSON; `cfd manifest` writes one).
        #[arg(long)]
        manifest: PathBuf,
        /// Folder of cfd.csv and failures.csv.
        #[arg(long)]
        out: PathBuf,
        /// Folder of the case folders (default OUT/work).
        #[arg(long)]
        work: Option<PathBuf>,
        /// Parallel workers (default: the cores).
        #[arg(long, default_value_t = default_workers())]
        workers: usize,
        /// Run only the shapes i, i+n, ... of the manifest: "i/n" (a Slurm array task).
        #[arg(long)]
        slice: Option<String>,
        /// Stop after this many jobs.
        #[arg(long)]
        max_jobs: Option<usize>,
        #[command(flatten)]
        keep: KeepArgs,
    },
    /// Run a manifest on a Slurm cluster: a job array whose task i runs `cfd batch --slice i/N`
    /// into OUT/tasks/i; with --wait, waits for the array and merges the tasks into OUT.
    Slurm {
        /// Manifest (JSON).
        #[arg(long)]
        manifest: PathBuf,
        /// Folder of the merged cfd.csv and failures.csv (on storage every node sees).
        #[arg(long)]
        out: PathBuf,
        /// Array tasks.
        #[arg(long, default_value_t = 4)]
        tasks: usize,
        /// Cores per task (each runs this many workers).
        #[arg(long, default_value_t = 1)]
        cpus_per_task: usize,
        /// Partition (default: the cluster's default).
        #[arg(long)]
        partition: Option<String>,
        /// Time limit per task (Slurm syntax, e.g. 12:00:00).
        #[arg(long)]
        time: Option<String>,
        /// The glidewright binary the nodes run (default: this one).
        #[arg(long)]
        binary: Option<PathBuf>,
        /// Only write OUT/slurm/array.sh; do not submit.
        #[arg(long)]
        no_submit: bool,
        /// Wait for the array to finish (`sbatch --wait`), merge, and report each task's end
        /// (`sacct`; `scontrol` on a cluster without accounting); fails if a task did not complete.
        #[arg(long)]
        wait: bool,
    },
    /// Write the data-set manifest: the base shapes, then morphs and hull samples in
    /// farthest-point order, every one at every angle.
    Manifest {
        /// Shapes beyond the 20 base shapes.
        #[arg(long, default_value_t = 400)]
        extra: usize,
        /// Random hull samples among the candidates (beside the 1900 morphs).
        #[arg(long, default_value_t = 2000)]
        pool: usize,
        /// Dirichlet concentration of the samples.
        #[arg(long, default_value_t = 1.0)]
        alpha: f64,
        /// Seed of the samples.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Angles of attack in degrees, comma-separated.
        #[arg(long, allow_hyphen_values = true, default_value = "-30,-15,0,5,10,15,30")]
        aoa: String,
        /// Mesh level.
        #[arg(long, default_value = DATASET_LEVEL)]
        level: String,
        #[command(flatten)]
        physics: PhysicsArgs,
        /// Put the CFD-verified optima of this file (`models/optima.json`) first, each at its own
        /// angle: a data set of another physics starts by verifying the page's optima in it.
        #[arg(long)]
        optima: Option<PathBuf>,
        /// Output manifest.
        #[arg(long, default_value = "models/dataset/manifest.json")]
        out: PathBuf,
    },
    /// Regenerate the data set's coverage report (DIR/README.md).
    Report {
        /// Data-set folder (cfd.csv, failures.csv, manifest.json).
        #[arg(long, default_value = "models/dataset")]
        data: PathBuf,
    },
    /// Rerun one stored row from its design vector and print new and stored coefficients.
    Reproduce {
        /// Shape id of the row.
        shape_id: String,
        /// Angle of attack of the row (deg).
        #[arg(long, allow_hyphen_values = true)]
        aoa: f64,
        /// Data-set folder.
        #[arg(long, default_value = "models/dataset")]
        data: PathBuf,
        #[command(flatten)]
        keep: KeepArgs,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Throughput benchmark: the data-set manifest's first morphs and hull samples (what most of
    /// the data set is; base shapes and the loop's designs are passed over) or the shapes named
    /// by `--ids`, at all their angles, through each pipeline version of `--pipelines` at once,
    /// the cores shared out among them; prints (shape, angle) samples per hour and, for an A/B,
    /// every angle's coefficients against the first version's (a markdown table).
    Bench {
        /// Shapes to run.
        #[arg(long, default_value_t = 4)]
        shapes: usize,
        /// Skip this many of the manifest's morphs and samples first.
        #[arg(long, default_value_t = 0)]
        from: usize,
        /// Run these shapes of the manifest instead (ids, comma-separated; any source).
        #[arg(long, value_delimiter = ',')]
        ids: Vec<String>,
        /// Pipeline versions, comma-separated, the first the baseline (`1,2`: the data set's
        /// first rows' pipeline, then today's default against it).
        #[arg(long, value_delimiter = ',', default_value = "2", value_parser = parse_pipeline)]
        pipelines: Vec<Pipeline>,
        /// Manifest to take them from.
        #[arg(long, default_value = "models/dataset/manifest.json")]
        manifest: PathBuf,
        /// Workers per version (default: the cores shared out among the versions, at least one).
        #[arg(long)]
        workers: Option<usize>,
        /// Mesh level (default: the manifest's).
        #[arg(long)]
        level: Option<String>,
        /// Keep the versions' data sets in DIR/pipeline-N/out (each a `cfd.csv` that `cfd merge`
        /// takes); DIR must be new or empty. By default they go with a temporary folder.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Sphere validation: Cd of a sphere (D = 0.1 m, seawater) at several Reynolds numbers
    /// against the standard drag curve.
    Sphere {
        /// Reynolds numbers on the diameter, comma-separated.
        #[arg(long, default_value = "100,8400,15600,100000")]
        re: String,
        /// Mesh level.
        #[arg(long, default_value = "medium")]
        level: String,
        /// Physics: kOmegaSST or laminar; on the wedge also kOmegaSSTLM and kkLOmega.
        #[arg(long, default_value = "kOmegaSST")]
        turbulence: String,
        /// simpleFoam iterations.
        #[arg(long, default_value_t = 400)]
        iterations: usize,
        /// Axisymmetric wall-resolved wedge (blockMesh, first cell y+ < 1) instead of the 3D
        /// snappyHexMesh pipeline with wall functions.
        #[arg(long)]
        wedge: bool,
        /// Freestream turbulence intensity on the wedge (fraction).
        #[arg(long, default_value_t = 0.001)]
        tu: f64,
        /// Parallel cases.
        #[arg(long, default_value_t = default_workers())]
        workers: usize,
    },
    /// Flat-plate validation of the wall-resolved models: skin friction along a 2D plate against
    /// Blasius' laminar line and the turbulent one, and the transition onset against
    /// Langtry-Menter's correlation; one case per (model, intensity), run in parallel.
    Plate {
        /// Models, comma-separated (kOmegaSSTLM, kOmegaSST, laminar).
        #[arg(long, default_value = "kOmegaSSTLM,laminar,kOmegaSST")]
        turbulence: String,
        /// Inlet turbulence intensities (fractions), comma-separated; each with every model but
        /// laminar.
        #[arg(long, default_value = "0.001,0.01")]
        tu: String,
        /// Reynolds number at the plate's end.
        #[arg(long, default_value_t = 1e7)]
        re: f64,
        /// simpleFoam iterations.
        #[arg(long, default_value_t = 4000)]
        iterations: usize,
        /// Parallel cases.
        #[arg(long, default_value_t = default_workers())]
        workers: usize,
        /// Write the table (markdown) here; the results as JSON beside it (.json).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Only print the table of an earlier run's JSON (its --out's .json).
        #[arg(long)]
        table_from: Option<PathBuf>,
    },
    /// Merge the rows of other batch output folders into one (every job once).
    Merge {
        /// Folder to merge into.
        #[arg(long)]
        into: PathBuf,
        /// Folders to merge from.
        from: Vec<PathBuf>,
    },
}

/// One worker per core.
pub fn default_workers() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

pub fn run(cmd: CfdCommand) -> Result<()> {
    match cmd {
        CfdCommand::Run {
            stl,
            units,
            aoa,
            physics,
            length,
            ref_area,
            level,
            full_domain,
            warm_start,
            case_dir,
            keep,
            json: as_json,
        } => {
            let kept = keep.take()?;
            let units = crate::shapes::units_or_auto(&units)?;
            let angles = parse_angles(&aoa)?;
            let bytes = crate::read_input(&stl)?;
            let units = match units {
                Some(u) => u,
                None => formats::detect_units(&bytes).with_context(|| format!("{} refused", stl.display()))?,
            };
            let hull = formats::read_hull_stl(&bytes, units).with_context(|| format!("{} refused", stl.display()))?;
            let mut settings = physics.settings(&hull, parse_level(&level)?)?;
            if let Some(l) = length {
                settings.refs.length = l;
            }
            if let Some(a) = ref_area {
                settings.refs.area = a;
            }
            settings.half_domain = !full_domain;
            settings.warm_start = warm_start;
            let tmp;
            let dir = match case_dir {
                Some(d) => d,
                None => {
                    tmp = tempfile::tempdir()?;
                    tmp.path().join("case")
                }
            };
            let name = stl.file_stem().map_or("hull".into(), |s| s.to_string_lossy().into_owned());
            let (options, bar) = crate::progress::hull_options(&name, kept.as_ref().map(|k| k.hull(&name)));
            let run = run_hull(&hull, &settings, &angles, &dir, &options);
            bar.finish_and_clear();
            let run = run?;
            if as_json {
                let out = StlRun { stl: stl.display().to_string(), run };
                println!("{}", serde_json::to_string_pretty(&out)?);
            } else {
                for a in &run.angles {
                    println!("{}", serde_json::to_string(a)?);
                }
            }
            Ok(())
        }
        CfdCommand::Compare { runs, names } => {
            let Some((a, b)) = names.split_once(',') else { bail!("--names must be two names: BASE,NEW") };
            if runs.len() % 2 != 0 {
                bail!("give the runs in pairs, BASE NEW; {} files is an odd count", runs.len());
            }
            let read = |path: &PathBuf| -> Result<StlRun> {
                serde_json::from_slice(&crate::read_input(path)?)
                    .with_context(|| format!("{} is not `cfd run --json` output", path.display()))
            };
            let mut pairs = Vec::new();
            for pair in runs.chunks(2) {
                let (base, new) = (read(&pair[0])?, read(&pair[1])?);
                let hull = Path::new(&base.stl).file_stem().map_or(base.stl.clone(), |s| s.to_string_lossy().into());
                pairs.push((hull, base.run, new.run));
            }
            print!("{}", glidewright_cfd::compare::table([a, b], &pairs));
            Ok(())
        }
        CfdCommand::Plate { turbulence, tu, re, iterations, workers, out, table_from } => match table_from {
            Some(path) => {
                let results: Vec<glidewright_cfd::plate::PlateResult> =
                    serde_json::from_str(&std::fs::read_to_string(&path)?)
                        .with_context(|| format!("{} is not a plate run's JSON", path.display()))?;
                print!("{}", glidewright_cfd::plate::table(&results));
                Ok(())
            }
            None => plate(&turbulence, &tu, re, iterations, workers, out.as_deref()),
        },
        CfdCommand::TransitionStudy { hulls, aoa, physics, out, table, work, keep, workers, table_only } => {
            transition_study(&hulls, &aoa, &physics, &out, &table, &work, &keep, workers, table_only)
        }
        CfdCommand::MeshStudy { shapes, levels, aoa, physics, workers, out, table_from } => match table_from {
            Some(path) => {
                let records: Vec<mesh_study::Record> = serde_json::from_str(&std::fs::read_to_string(&path)?)
                    .with_context(|| format!("{} is not a mesh-study JSON", path.display()))?;
                let levels: Vec<MeshLevel> = levels.split(',').map(|l| parse_level(l.trim())).collect::<Result<_>>()?;
                print!("{}", mesh_study::table(&records, &levels));
                Ok(())
            }
            None => mesh_study(&shapes, &levels, &aoa, &physics, workers, out.as_deref()),
        },
        CfdCommand::Batch { manifest, out, work, workers, slice, max_jobs, keep } => {
            let text = std::fs::read_to_string(&manifest).with_context(|| format!("reading {}", manifest.display()))?;
            let m = Manifest::from_json(&text).with_context(|| format!("{} refused", manifest.display()))?;
            let opts = RunOptions {
                work: work.unwrap_or_else(|| out.join("work")),
                out,
                workers,
                slice: slice.as_deref().map(parse_slice).transpose()?,
                max_jobs,
                keep: keep.take()?,
            };
            let summary = runner::run_manifest(&m, &opts, &|line| eprintln!("{line}"))?;
            println!("{}", serde_json::to_string(&summary)?);
            Ok(())
        }
        CfdCommand::Slurm { manifest, out, tasks, cpus_per_task, partition, time, binary, no_submit, wait } => {
            let text = std::fs::read_to_string(&manifest).with_context(|| format!("reading {}", manifest.display()))?;
            Manifest::from_json(&text).with_context(|| format!("{} refused", manifest.display()))?;
            let array = crate::slurm::ArrayJob {
                manifest: std::fs::canonicalize(&manifest)?,
                out: std::path::absolute(&out)?,
                tasks,
                cpus_per_task,
                partition,
                time,
                binary: match binary {
                    Some(b) => b,
                    None => std::env::current_exe()?,
                },
            };
            if !no_submit {
                crate::slurm::check_available()?;
            }
            let script = array.write_script()?;
            if no_submit {
                println!("{}", json!({"script": script}));
                return Ok(());
            }
            if !wait {
                let job = crate::slurm::submit(&script)?;
                eprintln!("submitted job array {job} ({tasks} tasks)");
                println!("{}", json!({"job": job, "script": script}));
                return Ok(());
            }
            eprintln!("submitting the job array ({tasks} tasks) and waiting for it (sbatch --wait)");
            let job = crate::slurm::submit_and_wait(&script)?;
            let states = crate::slurm::task_states(&job)?;
            for log in crate::slurm::silent_tasks(&array) {
                eprintln!("warning: a task left no rows; see {log}");
            }
            // What the tasks wrote is merged whatever their end: the runner keeps every row it
            // finished, and a second `cfd slurm` resumes the rest.
            let (rows, failures) = runner::merge(&out, &array.task_dirs())?;
            println!("{}", json!({"job": job, "rows_added": rows, "failures_added": failures, "tasks": states}));
            let ended_badly: Vec<String> = states
                .iter()
                .filter(|t| !t.completed())
                .map(|t| {
                    format!(
                        "task {} {} (exit {}; log {})",
                        t.task,
                        t.state,
                        t.exit_code,
                        array.task_log(t.task).display()
                    )
                })
                .collect();
            if !ended_badly.is_empty() {
                bail!(
                    "{} of {tasks} tasks did not complete: {}; their rows so far are merged, and the same command resumes them",
                    ended_badly.len(),
                    ended_badly.join("; ")
                );
            }
            Ok(())
        }
        CfdCommand::Manifest { extra, pool, alpha, seed, aoa, level, physics, optima, out } => {
            parse_level(&level)?;
            if !ConvexHull::ALPHA_RANGE.contains(&alpha) {
                bail!("--alpha must be in {:?}, not {alpha}", ConvexHull::ALPHA_RANGE);
            }
            let opts = CampaignOptions {
                extra_shapes: extra,
                sample_pool: pool,
                alpha,
                seed,
                angles: parse_angles(&aoa)?,
                mesh_level: level,
                iterations: physics.iterations_for(physics.model()?),
                turbulence: physics.turbulence.clone(),
                flow: Flow { rho: physics.rho, nu: physics.nu, speed: physics.speed },
                pipeline: physics.pipeline,
            };
            let mut m = campaign::dataset_manifest(&Library::shipped()?, &ShapeSpace::default(), &opts);
            if let Some(path) = optima {
                let optima = glidewright_lab::refine::read_optima(&path)?.into_iter().map(|o| runner::ShapeJob {
                    id: optimum_id(o.aoa_deg),
                    source: "design".into(),
                    params: Some(campaign::stored(o.params)),
                    stl: None,
                    angles: Some(vec![o.aoa_deg]),
                });
                m.queue_front(optima.collect(), runner::Front::First);
            }
            m.check()?;
            if let Some(dir) = out.parent() {
                std::fs::create_dir_all(dir)?;
            }
            std::fs::write(&out, serde_json::to_string(&m)?)?;
            eprintln!("{}: {} shapes, {} jobs", out.display(), m.shapes.len(), m.jobs().count());
            Ok(())
        }
        CfdCommand::Report { data } => {
            let rows = table::read_rows(&data.join("cfd.csv"))?;
            let failures = table::read_failures(&data.join("failures.csv"))?;
            let manifest = match std::fs::read_to_string(data.join("manifest.json")) {
                Ok(t) => Some(Manifest::from_json(&t)?),
                Err(_) => None,
            };
            let report = dataset::coverage_report(&rows, &failures, manifest.as_ref());
            std::fs::write(data.join("README.md"), &report)?;
            eprintln!("{}: {} rows, {} failures", data.join("README.md").display(), rows.len(), failures.len());
            Ok(())
        }
        CfdCommand::Reproduce { shape_id, aoa, data, keep, json: as_json } => {
            reproduce(&shape_id, aoa, &data, &keep, as_json)
        }
        CfdCommand::Bench { shapes, from, ids, pipelines, manifest, workers, level, out } => {
            let text = std::fs::read_to_string(&manifest).with_context(|| format!("reading {}", manifest.display()))?;
            let mut m = Manifest::from_json(&text)?;
            m.shapes = glidewright_cfd::bench::pick_shapes(&m, &ids, from, shapes)
                .with_context(|| format!("choosing the shapes of {}", manifest.display()))?;
            if let Some(level) = level {
                m.mesh_level = parse_level(&level)?.name.to_string();
            }
            if pipelines.is_empty() {
                bail!("--pipelines names no version");
            }
            let workers = workers.unwrap_or((default_workers() / pipelines.len()).max(1));
            if let Some(dir) = &out {
                if dir.read_dir().map(|mut d| d.next().is_some()).unwrap_or(dir.exists()) {
                    bail!("--out {} exists and is not empty: a bench would resume its rows", dir.display());
                }
            }
            let tmp = tempfile::tempdir()?;
            let dir = out.as_deref().unwrap_or(tmp.path());
            let bench = glidewright_cfd::bench::run(&m, &pipelines, workers, dir, &|line| eprintln!("{line}"))?;
            print!("{}", bench.table());
            Ok(())
        }
        CfdCommand::Sphere { re, level, turbulence, iterations, wedge, tu, workers } => {
            sphere(&re, &level, &turbulence, iterations, wedge.then_some(tu), workers)
        }
        CfdCommand::Merge { into, from } => {
            let (rows, failures) = runner::merge(&into, &from)?;
            println!("{}", json!({"rows_added": rows, "failures_added": failures}));
            Ok(())
        }
    }
}

/// Reruns a stored row: the same design vector and settings through the same pipeline.
fn reproduce(shape_id: &str, aoa: f64, data: &Path, keep: &KeepArgs, as_json: bool) -> Result<()> {
    let kept = keep.take()?;
    let rows = table::read_rows(&data.join("cfd.csv"))?;
    let row = rows
        .iter()
        .find(|r| r.shape_id == shape_id && (r.aoa_deg - aoa).abs() < 1e-6)
        .with_context(|| format!("no row {shape_id} at {aoa} deg in {}", data.join("cfd.csv").display()))?;
    let tmp = tempfile::tempdir()?;
    let (options, bar) = crate::progress::hull_options(shape_id, kept.as_ref().map(|k| k.hull(shape_id)));
    let out = dataset::reproduce(row, &tmp.path().join("case"), &options);
    bar.finish_and_clear();
    let out = out?;
    if as_json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        let (new, stored, rel) = (&out.new, &out.stored, &out.relative_difference);
        for (key, new, stored, rel) in
            [("cd", new.cd, stored.cd, rel.cd), ("cl", new.cl, stored.cl, rel.cl), ("cm", new.cm, stored.cm, rel.cm)]
        {
            // Numbers as the JSON writes them, so the two outputs agree digit for digit.
            println!("{key}: new {} stored {} ({:+.3} %)", json!(new), json!(stored), 100.0 * rel);
        }
    }
    Ok(())
}

/// `turbulence`: comma-separated models, each run at every Reynolds number (one pool of jobs).
/// `wedge_tu`: run the axisymmetric wedge with this freestream turbulence intensity.
fn sphere(
    re: &str,
    level: &str,
    turbulence: &str,
    iterations: usize,
    wedge_tu: Option<f64>,
    workers: usize,
) -> Result<()> {
    use glidewright_cfd::sphere::{self, Setup};
    let level = parse_level(level)?;
    let setups: Vec<Setup> = turbulence
        .split(',')
        .map(str::trim)
        .map(|m| match wedge_tu {
            Some(tu) => WedgeModel::by_name(m).map(|w| Setup::Wedge(w, tu)).with_context(|| {
                format!("--turbulence on the wedge must be laminar, kOmegaSST, kOmegaSSTLM or kkLOmega, not '{m}'")
            }),
            None => Ok(Setup::Pipeline(parse_model(m)?, level)),
        })
        .collect::<Result<_>>()?;
    let res: Vec<f64> = re
        .split(',')
        .map(|r| r.trim().parse::<f64>().ok().filter(|v| v.is_finite() && *v > 0.0))
        .collect::<Option<_>>()
        .with_context(|| format!("--re must be positive numbers, comma-separated, not '{re}'"))?;
    let tmp = tempfile::tempdir()?;
    let jobs: Vec<(usize, Setup, f64)> = setups
        .iter()
        .flat_map(|&m| res.iter().map(move |&r| (m, r)))
        .enumerate()
        .map(|(i, (m, r))| (i, m, r))
        .collect();
    let lines = crate::progress::Lines::new();
    let mut results = glidewright_cfd::run_parallel(jobs, workers, |(i, setup, re)| {
        let (options, bar) = lines.hull_options(&format!("{} at Re {re}", setup.model_name()));
        let result = sphere::run_case(setup, re, iterations, &tmp.path().join(format!("case{i}")), &options);
        bar.finish_and_clear();
        result
    });
    results.sort_by(|a, b| a.model.cmp(&b.model).then(a.re.total_cmp(&b.re)));
    print!("{}", sphere::table(&results));
    Ok(())
}

/// "i/n" with i < n.
fn parse_slice(s: &str) -> Result<(usize, usize)> {
    let parsed = s.split_once('/').and_then(|(i, n)| Some((i.trim().parse().ok()?, n.trim().parse().ok()?)));
    match parsed {
        Some((i, n)) if i < n => Ok((i, n)),
        _ => bail!("--slice must be i/n with 0 <= i < n, not '{s}'"),
    }
}

fn plate(turbulence: &str, tu: &str, re: f64, iterations: usize, workers: usize, out: Option<&Path>) -> Result<()> {
    use glidewright_cfd::plate::{self, Plate};
    if !(re.is_finite() && (1e3..=1e9).contains(&re)) || iterations < 20 {
        bail!("--re must be in [1e3, 1e9] and --iterations at least 20");
    }
    let intensities: Vec<f64> = tu
        .split(',')
        .map(|t| t.trim().parse::<f64>().ok().filter(|v| v.is_finite() && *v > 0.0 && *v <= 0.2))
        .collect::<Option<_>>()
        .with_context(|| format!("--tu must be fractions in (0, 0.2], comma-separated, not '{tu}'"))?;
    let mut cases = Vec::new();
    for name in turbulence.split(',').map(str::trim) {
        let model = parse_model(name)?;
        let tus: &[f64] = if model == Turbulence::Laminar { &intensities[..1] } else { &intensities };
        cases.extend(tus.iter().map(|&tu| Plate { model, tu, re_length: re, iterations, flow: Flow::default() }));
    }
    let tmp = tempfile::tempdir()?;
    let cases: Vec<_> = cases.into_iter().enumerate().collect();
    let results: Vec<_> = glidewright_cfd::run_parallel(cases, workers, |(i, case)| {
        match case.run(&tmp.path().join(format!("plate{i}"))) {
            Ok(r) => {
                eprintln!("{} at Tu {}: onset Re_x {:?}, {:.0} s", r.model, r.tu, r.onset_re_x, r.seconds);
                Some(r)
            }
            Err(e) => {
                eprintln!("{} at Tu {}: failed: {e}", case.model.name(), case.tu);
                None
            }
        }
    })
    .into_iter()
    .flatten()
    .collect();
    let table = plate::table(&results);
    println!("{table}");
    if let Some(path) = out {
        glidewright_lab::refine::write_whole(path, table.as_bytes())?;
        glidewright_lab::refine::write_whole(
            &path.with_extension("json"),
            serde_json::to_string(&results)?.as_bytes(),
        )?;
    }
    Ok(())
}

/// The verified optima a transition study reads its `optimum:DEG` hulls from and records its
/// transition-model runs of them in.
const OPTIMA: &str = "models/optima.json";

/// A transition-study hull: its record name, its mesh, and for a verified optimum the refine
/// round that made it.
struct StudyHull {
    name: String,
    mesh: TriMesh,
    round: Option<usize>,
}

/// The hull a transition-study name stands for.
fn study_hull(name: &str, lib: &Library, space: &ShapeSpace) -> Result<StudyHull> {
    let (id, params, round) = if let Some(seed) = name.strip_prefix("sample:") {
        let seed: u64 = seed.parse().with_context(|| format!("'{name}': the seed must be a whole number"))?;
        (name.replace(':', "-"), lib.hull().sample(1, 1.0, seed).remove(0).0, None)
    } else if let Some(deg) = name.strip_prefix("optimum:") {
        let deg: f64 = deg.parse().with_context(|| format!("'{name}': the angle must be a number"))?;
        let optimum = glidewright_lab::refine::read_optima(Path::new(OPTIMA))?
            .into_iter()
            .find(|o| (o.aoa_deg - deg).abs() < 1e-9)
            .with_context(|| format!("{OPTIMA} has no verified optimum at {deg} deg"))?;
        (optimum_id(deg), optimum.params, Some(optimum.round))
    } else {
        let shape = lib.get(name).with_context(|| format!("no base shape '{name}' (or sample:SEED, optimum:DEG)"))?;
        (name.to_string(), shape.params.clone(), None)
    };
    let mesh = space.deform(&params).with_context(|| format!("hull {name}"))?;
    Ok(StudyHull { name: id, mesh, round })
}

#[allow(clippy::too_many_arguments)]
fn transition_study(
    hulls: &str,
    aoa: &str,
    physics: &str,
    out: &Path,
    table: &Path,
    work: &Path,
    keep: &str,
    workers: usize,
    table_only: bool,
) -> Result<()> {
    use glidewright_cfd::transition::{self, Study, PHYSICS};
    if !table_only {
        let (lib, space) = (Library::shipped()?, ShapeSpace::default());
        let chosen: Vec<StudyHull> =
            hulls.split(',').map(str::trim).map(|n| study_hull(n, &lib, &space)).collect::<Result<_>>()?;
        let design_rounds: Vec<(String, usize)> =
            chosen.iter().filter_map(|h| h.round.map(|r| (h.name.clone(), r))).collect();
        let named: Vec<(String, TriMesh)> = chosen.into_iter().map(|h| (h.name, h.mesh)).collect();
        let physics: Vec<_> = physics
            .split(',')
            .map(|p| {
                PHYSICS
                    .into_iter()
                    .find(|q| q.name == p.trim())
                    .with_context(|| format!("--physics takes sst, sstlm, sstlm-tu1, laminar, not '{p}'"))
            })
            .collect::<Result<_>>()?;
        let keep: Vec<String> = keep.split(',').map(|k| k.trim().replace(':', "-")).filter(|k| !k.is_empty()).collect();
        std::fs::create_dir_all(work)?;
        if let Some(dir) = out.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let study = Study {
            hulls: &named,
            angles: &parse_angles(aoa)?,
            physics: &physics,
            flow: Flow::default(),
            out,
            work,
            keep: &keep,
            workers,
            design_rounds: &design_rounds,
        };
        study.run(&|line| eprintln!("{line}"))?;
    }
    let records = transition::read_records(out)?;
    glidewright_lab::refine::write_whole(table, transition::table(&records).as_bytes())?;
    eprintln!("{}: {} records", table.display(), records.len());
    // The page's optima carry their transition-model figures beside the SST ones.
    let optima_path = Path::new(OPTIMA);
    if optima_path.exists() {
        let mut optima = glidewright_lab::refine::read_optima(optima_path)?;
        let changed = glidewright_lab::refine::adopt_transitional(&mut optima, &records);
        if changed > 0 {
            glidewright_lab::refine::write_optima(optima_path, &optima)?;
            eprintln!("{OPTIMA}: the transition model's figures of {changed} optima recorded");
        }
    }
    Ok(())
}

fn mesh_study(
    shapes: &str,
    levels: &str,
    aoa: &str,
    physics: &PhysicsArgs,
    workers: usize,
    out: Option<&Path>,
) -> Result<()> {
    let lib = glidewright_hull::Library::shipped()?;
    let space = glidewright_hull::ShapeSpace::default();
    let angles = parse_angles(aoa)?;
    let levels: Vec<MeshLevel> = levels.split(',').map(|l| parse_level(l.trim())).collect::<Result<_>>()?;
    let request = physics.request()?;
    let hulls: Vec<(String, TriMesh)> = shapes
        .split(',')
        .map(str::trim)
        .map(|name| {
            let shape = lib.get(name).with_context(|| format!("no base shape '{name}'"))?;
            let hull = space.deform(&shape.params).with_context(|| format!("base shape {name}"))?;
            Ok((name.to_string(), hull))
        })
        .collect::<Result<_>>()?;
    let tmp = tempfile::tempdir()?;
    let records = mesh_study::run(&hulls, &levels, &angles, &request, workers, tmp.path(), &|line| eprintln!("{line}"));
    if let Some(path) = out {
        std::fs::write(path, serde_json::to_string_pretty(&records)?)?;
    }
    print!("{}", mesh_study::table(&records, &levels));
    Ok(())
}
