//! `glidewright`: the native lab. Argument parsing and glue only; the work lives in the
//! library crates (`glidewright-hull`, `glidewright-basefit`, `glidewright-cfd`,
//! `glidewright-surrogate`, `glidewright-dynamics`, `glidewright-design`, `glidewright-protocol`,
//! `glidewright-sim`; CMA-ES comes through `glidewright-design`). Exit code 0 on success, 1 on
//! any error (printed as one readable chain on stderr), 2 on bad usage (clap).

mod acquire;
mod cfd;
mod fabricate;
mod glider_sim;
mod link;
mod optimize;
mod progress;
mod refine;
mod serve;
mod shapes;
mod simulate;
mod slurm;
mod surrogate;
mod verify;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "glidewright", version, about = "Design efficient underwater gliders: the native lab")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The base shapes and the convex hull they span.
    Shapes {
        #[command(subcommand)]
        command: shapes::ShapesCommand,
    },
    /// OpenFOAM ground truth.
    Cfd {
        #[command(subcommand)]
        command: cfd::CfdCommand,
    },
    /// Turn a design file into a mesh (STL/OBJ) and print its measures.
    Design {
        /// Design file (JSON with `version` and `params`).
        file: PathBuf,
        /// Write a binary STL here.
        #[arg(long)]
        stl: Option<PathBuf>,
        /// Write an OBJ here.
        #[arg(long)]
        obj: Option<PathBuf>,
        /// Units of the written files: mm (files for people, what slicers expect) or m.
        #[arg(long, default_value = "mm")]
        units: String,
        /// Print measures as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Train the neural surrogate on the CFD data set (models/surrogate.*, surrogate-report.md).
    Train(surrogate::TrainArgs),
    /// The recipe study: each training choice cross-validated by shape, side by side
    /// (docs/data/recipe.md).
    Recipe(surrogate::RecipeStudyArgs),
    /// Queue the hulls the surrogate is least sure of (ensemble spread x distance to the data)
    /// at the front of the data set's manifest.
    Acquire(acquire::AcquireArgs),
    /// Surrogate predictions: JSON lines {"params": [...], "aoa_deg": x} on stdin, one JSON line
    /// each on stdout (cd, cl, cm, ld, uncertainty; `valid`: the hull's geometry; `in_range`: a
    /// valid hull at an angle the data set covers). A bad line gets an error line.
    Eval {
        /// Folder of surrogate.json and surrogate.safetensors.
        #[arg(long, default_value = "models")]
        model: PathBuf,
        /// Add each line's hull features (`hull_features`, in the order of the hull crate's
        /// FEATURE_NAMES), as a model with hull features measures them.
        #[arg(long)]
        hull_features: bool,
    },
    /// Maximise L/D over the convex hull of the base shapes on the surrogate (CMA-ES).
    Optimize(optimize::OptimizeArgs),
    /// Optimal designs over a grid of angles: the efficiency-versus-AoA curve.
    Sweep(optimize::SweepArgs),
    /// Re-simulate optimal designs with OpenFOAM: predicted vs CFD L/D, and the baselines.
    Verify(verify::VerifyArgs),
    /// The loop: optimise at the Table I angles, verify in OpenFOAM (through the campaign),
    /// retrain, optimise again; one step per call, with the report of every round.
    Refine(refine::RefineArgs),
    /// Fly a design (or Graver's Slocum) from rest into its steady glide, or through dive cycles.
    Simulate(simulate::SimulateArgs),
    /// Print-ready parts of a design: the flooded shell around the hardware tube, cut into
    /// bed-sized parts (STL in mm, parts.json, README.txt assembly order)
    Fabricate(fabricate::FabricateArgs),
    /// A simulated glider speaking the link protocol on a pty (its path printed first) and/or a WebSocket.
    GliderSim(glider_sim::GliderSimArgs),
    /// Talk to a glider (or the simulator's pty) over serial: parameters, commands, telemetry.
    Link(link::LinkArgs),
    /// Serve the browser designer (www/ and models/) with correct MIME types.
    Serve {
        /// Folder with index.html.
        #[arg(long, default_value = "www")]
        dir: PathBuf,
        /// Folder served under /models/.
        #[arg(long, default_value = "models")]
        models: PathBuf,
        /// Port on 127.0.0.1 (PORT in the environment also sets it).
        #[arg(long, env = "PORT", default_value_t = 8080)]
        port: u16,
    },
}

fn main() {
    // Output piped into a reader that stops early (`| head`) ends the program quietly, as it
    // does any Unix tool, instead of panicking in `println!` on the broken pipe.
    // SAFETY: restoring the default disposition of one signal before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Shapes { command } => shapes::run(command),
        Command::Cfd { command } => cfd::run(command),
        Command::Design { file, stl, obj, units, json } => {
            shapes::design(&file, stl.as_deref(), obj.as_deref(), &units, json)
        }
        Command::Serve { dir, models, port } => serve::serve(&dir, &models, port),
        Command::Train(args) => surrogate::train(&args).map(|training| print!("{training}")),
        Command::Recipe(args) => surrogate::recipe_study(&args).map(|table| print!("{table}")),
        Command::Acquire(args) => acquire::run(&args),
        Command::Eval { model, hull_features } => surrogate::eval(&model, hull_features),
        Command::Simulate(args) => simulate::run(&args),
        Command::Fabricate(args) => fabricate::run(&args),
        Command::GliderSim(args) => glider_sim::run(&args),
        Command::Link(args) => link::run(&args),
        Command::Optimize(args) => optimize::run_optimize(&args),
        Command::Sweep(args) => optimize::run_sweep(&args),
        Command::Verify(args) => verify::run(&args),
        Command::Refine(args) => refine::run(&args),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        // A value the command refuses is a usage error, like clap's own.
        std::process::exit(if e.downcast_ref::<Usage>().is_some() { 2 } else { 1 });
    }
}

/// An option or input value a command refuses before it starts: exit code 2.
#[derive(Debug)]
pub struct Usage(pub String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// A [`Usage`] error.
pub fn usage(message: impl Into<String>) -> anyhow::Error {
    Usage(message.into()).into()
}

/// The most an input file may hold: larger (or a stream that never ends) is refused, not
/// buffered.
pub const MAX_INPUT_BYTES: u64 = 200 << 20;

/// Refuses an output path no file can be written to (a folder, or in a folder that does not
/// exist) before any work is done for it.
pub fn check_out_file(path: &std::path::Path) -> anyhow::Result<()> {
    if path.is_dir() {
        return Err(usage(format!("{} is a folder; give a file name", path.display())));
    }
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() && !dir.is_dir() => {
            Err(usage(format!("{}: the folder {} does not exist", path.display(), dir.display())))
        }
        _ => Ok(()),
    }
}

/// Reads `path` whole, refusing more than [`MAX_INPUT_BYTES`].
pub fn read_input(path: &std::path::Path) -> anyhow::Result<Vec<u8>> {
    use std::io::Read as _;
    let file = std::fs::File::open(path).map_err(|e| anyhow::anyhow!("reading {}: {e}", path.display()))?;
    let mut bytes = Vec::new();
    file.take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| anyhow::anyhow!("reading {}: {e}", path.display()))?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(usage(format!("{} holds more than {} MB: refused", path.display(), MAX_INPUT_BYTES >> 20)));
    }
    Ok(bytes)
}
