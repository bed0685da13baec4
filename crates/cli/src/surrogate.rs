//! `glidewright train` and `glidewright eval`: the neural surrogate.

use std::io::{BufRead as _, Write as _};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use glidewright_design::Evaluator;
use glidewright_lab::training::{self, load_model, training_set, TrainJob, Training, TrainingSet};
use glidewright_surrogate::recipe;
use glidewright_surrogate::train::{self, Schedule, TrainOptions};
use glidewright_surrogate::{fnv64, Surrogate};
use serde_json::json;

/// After the warm-up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ScheduleArg {
    /// Constant at the peak rate (the paper's recipe).
    Constant,
    /// Cosine decay to zero.
    Cosine,
}

/// What the network learns for drag.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CdScale {
    /// ln Cd.
    Log,
    /// Cd (the paper's).
    Linear,
}

/// What each ensemble member trains on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Resample {
    /// Every row; members differ in their initialisation only.
    None,
    /// Each its own bootstrap draw of the non-base shapes.
    Shapes,
}

/// The training recipe: `glidewright train`'s options, `TrainOptions` at the edge.
#[derive(clap::Args, Clone, Debug)]
pub struct RecipeArgs {
    /// Epochs: 400, twice the paper's, with the L/D term of the loss the pair that won the
    /// recipe study (docs/data/recipe-at-1750.md: 9.6 % against 12.2 %; 800 gave no more).
    #[arg(long, default_value_t = 400)]
    pub epochs: usize,
    /// Peak learning rate (Adam).
    #[arg(long, default_value_t = 0.1)]
    pub lr: f64,
    /// After the 10 warm-up epochs: constant (the paper's recipe) or cosine decay, the default
    /// because it beats constant on held-out shapes (docs/data/schedules.md).
    #[arg(long, value_enum, default_value_t = ScheduleArg::Cosine)]
    pub schedule: ScheduleArg,
    /// Ensemble members.
    #[arg(long, default_value_t = 5)]
    pub members: usize,
    /// Hidden-layer widths, comma-separated (three: the paper's 4-layer MLP). 48 wide by
    /// default: with the hull features it matched 64 on held-out shapes at two thirds of
    /// the multiply-adds, which keeps the features within the speed targets
    /// (docs/data/features-at-2208.md).
    #[arg(long, default_value = "48,48,48")]
    pub hidden: String,
    /// Seed of the folds, initialisation and batches (the lockbox is fixed).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// What the network learns for drag: log (ln Cd, the default: it beat linear on the
    /// cross-validated figures of three seeds, docs/data/cd-scale.md) or linear (the paper's Cd).
    #[arg(long, value_enum, default_value_t = CdScale::Log)]
    pub cd_scale: CdScale,
    /// What each ensemble member trains on: none (every row) or shapes (each its own
    /// bootstrap draw of the non-base shapes, so the ensemble's spread grows where the data is
    /// thin; worse on held-out shapes, docs/data/resample.md).
    #[arg(long, value_enum, default_value_t = Resample::None)]
    pub resample: Resample,
    /// Adam's decoupled weight decay (AdamW); 0 is the paper's plain Adam.
    #[arg(long, default_value_t = 0.0)]
    pub weight_decay: f64,
    /// Weight of the L/D term in the loss (the MSE of the predicted Cl/Cd over its spread,
    /// beside the outputs' MSE); 0 is the paper's loss. 1 by default: on held-out shapes at
    /// 2497 rows it beat 0.3 at two seeds (8.3 / 8.2 % against 8.9 / 8.6 %) and 0.1 (9.4 %,
    /// docs/data/recipe.md); at 1750 rows, before training cut its batches evenly, 0.3 had won
    /// (docs/data/recipe-at-1750.md). The figure the page shows is L/D.
    #[arg(long, default_value_t = 1.0)]
    pub ld_loss: f64,
    /// Give the network the hull's shape features (volume-scaled areas, extents, centroid)
    /// beside the design vector and the angle: on by default (`--hull-features false` for
    /// the design vector and angle alone), as they beat the design vector alone on held-out
    /// shapes (docs/data/features-at-2208.md).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set, num_args = 0..=1, default_missing_value = "true")]
    pub hull_features: bool,
}

impl Default for RecipeArgs {
    fn default() -> Self {
        <RecipeCli as clap::Parser>::parse_from(["recipe"]).recipe
    }
}

/// A parser of the recipe alone, for its defaults.
#[derive(clap::Parser)]
struct RecipeCli {
    #[command(flatten)]
    recipe: RecipeArgs,
}

impl RecipeArgs {
    /// The library's options.
    pub fn options(&self) -> Result<TrainOptions> {
        let hidden: Vec<usize> = self
            .hidden
            .split(',')
            .map(|w| w.trim().parse::<usize>())
            .collect::<Result<_, _>>()
            .ok()
            .filter(|h: &Vec<usize>| !h.is_empty() && h.iter().all(|&w| w > 0))
            .with_context(|| format!("--hidden must be comma-separated positive widths, not '{}'", self.hidden))?;
        if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            bail!("--weight-decay must be a finite number >= 0, not {}", self.weight_decay);
        }
        Ok(TrainOptions {
            hidden,
            epochs: self.epochs,
            lr: self.lr,
            schedule: match self.schedule {
                ScheduleArg::Constant => Schedule::Constant,
                ScheduleArg::Cosine => Schedule::Cosine,
            },
            members: self.members,
            seed: self.seed,
            log_cd: self.cd_scale == CdScale::Log,
            resample_shapes: self.resample == Resample::Shapes,
            weight_decay: self.weight_decay,
            ld_loss: self.ld_loss,
            hull_features: self.hull_features,
            ..TrainOptions::paper()
        })
    }

    /// The options as `glidewright train` flags, for the report's command line.
    fn flags(&self) -> String {
        fn value(v: impl clap::ValueEnum) -> String {
            v.to_possible_value().map(|p| p.get_name().to_string()).unwrap_or_default()
        }
        let mut f = format!(
            "--epochs {} --lr {} --schedule {} --members {} --hidden {} --seed {} --cd-scale {}",
            self.epochs,
            self.lr,
            value(self.schedule),
            self.members,
            self.hidden,
            self.seed,
            value(self.cd_scale)
        );
        if self.resample == Resample::Shapes {
            f += " --resample shapes";
        }
        if self.weight_decay != 0.0 {
            f += &format!(" --weight-decay {}", self.weight_decay);
        }
        if self.ld_loss != 0.0 {
            f += &format!(" --ld-loss {}", self.ld_loss);
        }
        f += &format!(" --hull-features {}", self.hull_features);
        f
    }
}

/// `glidewright train`.
#[derive(clap::Args, Clone, Debug)]
pub struct TrainArgs {
    /// Data-set folder (its cfd.csv).
    #[arg(long, default_value = "models/dataset")]
    pub data: PathBuf,
    /// Where the model and report go.
    #[arg(long, default_value = "models")]
    pub out: PathBuf,
    #[command(flatten)]
    pub recipe: RecipeArgs,
    /// Cross-validation folds by shape over the shapes outside the lockbox, for the report
    /// (each trains the ensemble again); 0 skips them.
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// Train on the first N rows of cfd.csv only: the data set only grows at its end, so this
    /// retrains a model as it was trained when the set had N rows.
    #[arg(long)]
    pub rows: Option<usize>,
    /// Retrain only if the data set's converged rows have grown by at least this fraction
    /// since the model in --out was trained (0.1: by a tenth); otherwise say so and keep it.
    #[arg(long)]
    pub if_grown: Option<f64>,
}

impl TrainArgs {
    /// `glidewright train`'s defaults on `data`, into `out`.
    pub fn defaults(data: &Path, out: &Path) -> TrainArgs {
        TrainArgs {
            data: data.to_path_buf(),
            out: out.to_path_buf(),
            recipe: RecipeArgs::default(),
            folds: 5,
            rows: None,
            if_grown: None,
        }
    }
}

/// Trains, writes the model and its report into `a.out` (or keeps the model there, with
/// `--if-grown`), and says which.
pub fn train(a: &TrainArgs) -> Result<Training> {
    let opts = a.recipe.options()?;
    let mut command = format!("glidewright train {} --folds {}", a.recipe.flags(), a.folds);
    if let Some(n) = a.rows {
        command += &format!(" --rows {n}");
    }
    let job = TrainJob {
        data: &a.data,
        rows: a.rows,
        options: &opts,
        folds: a.folds,
        out: &a.out,
        command: &command,
        if_grown: a.if_grown,
    };
    Ok(training::train(&job, &|line| eprintln!("{line}"))?)
}

/// `glidewright recipe`: the recipe study.
#[derive(clap::Args, Clone, Debug)]
pub struct RecipeStudyArgs {
    /// Data-set folder (its cfd.csv).
    #[arg(long, default_value = "models/dataset")]
    pub data: PathBuf,
    /// The first N rows of cfd.csv (the campaign appends while a study runs; pin it so every
    /// variant sees the same rows). Default: all rows.
    #[arg(long)]
    pub rows: Option<usize>,
    /// The table.
    #[arg(long, default_value = "docs/data/recipe.md")]
    pub out: PathBuf,
    /// Each variant's result, kept so a killed study resumes where it stopped.
    #[arg(long, default_value = "docs/data/recipe")]
    pub cache: PathBuf,
    /// Cross-validation folds by shape.
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// Only these variants (comma-separated names); the table still lists every one run before.
    #[arg(long)]
    pub only: Option<String>,
    /// The default recipe the variants change one thing of.
    #[command(flatten)]
    pub recipe: RecipeArgs,
}

/// Runs the study's variants not yet in the cache, then writes the table of all; returns it.
pub fn recipe_study(a: &RecipeStudyArgs) -> Result<String> {
    let default = a.recipe.options()?;
    let TrainingSet { samples, rows, source } = training_set(&a.data, a.rows)?;
    let hash = source.fnv64;
    let variants = recipe::variants(&default);
    if let Some(only) = &a.only {
        for name in only.split(',') {
            if !variants.iter().any(|v| v.name == name) {
                let names: Vec<&str> = variants.iter().map(|v| v.name).collect();
                bail!("--only: no variant '{name}' (there are {})", names.join(", "));
            }
        }
    }
    let key = fnv64(format!("{hash} {} --folds {}", a.recipe.flags(), a.folds).as_bytes());
    std::fs::create_dir_all(&a.cache)?;
    let mut outcomes = Vec::new();
    for v in &variants {
        let path = a.cache.join(format!("{}-{key}.json", v.name));
        let cached = std::fs::read_to_string(&path).ok().and_then(|t| serde_json::from_str::<recipe::Outcome>(&t).ok());
        let wanted = a.only.as_ref().is_none_or(|o| o.split(',').any(|n| n == v.name));
        let outcome = match cached {
            Some(o) => recipe::Outcome { macs: recipe::multiply_adds(&v.model), ..o },
            None if wanted => {
                eprintln!("recipe: {} ({}) ...", v.name, v.change);
                let o = recipe::run(&samples, v, a.folds, default.seed)?;
                eprintln!("recipe: {} L/D error {:.1} %, {:.0} s", v.name, 100.0 * o.scores.ld_error, o.seconds);
                // Written whole, then renamed: a killed study leaves no half file to trust.
                let tmp = path.with_extension("json.tmp");
                std::fs::write(&tmp, serde_json::to_string_pretty(&o)?)?;
                std::fs::rename(&tmp, &path)?;
                o
            }
            None => continue,
        };
        outcomes.push(outcome);
    }
    let pool = train::outside_lockbox(&samples);
    let shapes: std::collections::BTreeSet<&str> =
        pool.iter().filter(|s| !s.base).map(|s| s.shape_id.as_str()).collect();
    let about = format!(
        "Data: the first {rows} rows of `models/dataset/cfd.csv` (hash {hash}), {} converged; outside the lockbox {} rows, \
         {} non-base shapes held out in turn.",
        samples.len(),
        pool.len(),
        shapes.len()
    );
    // The flags spell the L/D loss only when it is on (so the cache's keys, older than the
    // option, still match); the command a reader reruns spells it either way.
    let ld = if a.recipe.ld_loss == 0.0 { " --ld-loss 0" } else { "" };
    let command = format!("glidewright recipe --rows {rows} {}{ld} --folds {}", a.recipe.flags(), a.folds);
    let table = recipe::markdown(&outcomes, &command, &about);
    if let Some(dir) = a.out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(&a.out, &table)?;
    Ok(table)
}

/// Loads `surrogate.json` and `surrogate.safetensors` from the folder `model`.
pub fn load(model: &Path) -> Result<Surrogate> {
    Ok(load_model(model)?)
}

/// JSON lines in, JSON lines out; a bad line gets an error line and the stream goes on.
pub fn eval(model: &Path, hull_features: bool) -> Result<()> {
    let surrogate = load(model)?;
    let mut evaluator = Evaluator::new(hull_features);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    // Lines as bytes: a line that is not UTF-8 gets its error line like any other bad line,
    // and the stream goes on.
    for line in std::io::stdin().lock().split(b'\n') {
        let bytes = line?;
        if bytes.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        let text = match evaluator.answer_line(&surrogate, &bytes) {
            Ok(answer) => serde_json::to_string(&answer)?,
            Err(e) => json!({"error": format!("{:#}", anyhow::Error::from(e))}).to_string(),
        };
        writeln!(out, "{text}")?;
        out.flush()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_recipe_is_the_papers_with_a_cosine_schedule_ln_cd_400_epochs_the_ld_loss_and_the_hull_features() {
        assert!(
            RecipeArgs::default().options().unwrap()
                == TrainOptions {
                    schedule: Schedule::Cosine,
                    log_cd: true,
                    epochs: 400,
                    ld_loss: 1.0,
                    hull_features: true,
                    hidden: vec![48, 48, 48],
                    ..TrainOptions::paper()
                }
        );
    }

    #[test]
    fn the_hull_features_are_switched_off_by_value_and_on_by_the_bare_flag() {
        let parse = |args: &[&str]| {
            <RecipeCli as clap::Parser>::try_parse_from(std::iter::once("recipe").chain(args.iter().copied()))
                .map(|c| c.recipe.hull_features)
        };
        assert!(parse(&[]).unwrap());
        assert!(!parse(&["--hull-features", "false"]).unwrap());
        assert!(parse(&["--hull-features"]).unwrap());
        assert!(parse(&["--hull-features", "maybe"]).is_err());
    }
}
