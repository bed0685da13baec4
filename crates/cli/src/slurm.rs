//! `glidewright cfd slurm`: the batch runner as a Slurm job array. Slurm schedules; each array
//! task runs the same resumable runner on its slice of the manifest into its own folder, and the
//! runner's merge joins them. Nothing here schedules or polls anything itself: `sbatch --wait`
//! waits, and `sacct` (or, on a cluster without accounting, `scontrol`) says how each task ended.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};

/// One manifest as a job array.
pub struct ArrayJob {
    pub manifest: PathBuf,
    pub out: PathBuf,
    pub tasks: usize,
    pub cpus_per_task: usize,
    pub partition: Option<String>,
    pub time: Option<String>,
    pub binary: PathBuf,
}

fn quoted(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', r"'\''"))
}

impl ArrayJob {
    /// Output folders of the array tasks.
    pub fn task_dirs(&self) -> Vec<PathBuf> {
        (0..self.tasks).map(|i| self.out.join("tasks").join(i.to_string())).collect()
    }

    /// The log Slurm writes task `i`'s output to.
    pub fn task_log(&self, i: usize) -> PathBuf {
        self.out.join("slurm").join(format!("task-{i}.log"))
    }

    /// Writes OUT/slurm/array.sh and returns its path.
    pub fn write_script(&self) -> Result<PathBuf> {
        if self.tasks == 0 || self.cpus_per_task == 0 {
            bail!("--tasks and --cpus-per-task must be at least 1");
        }
        let dir = self.out.join("slurm");
        std::fs::create_dir_all(&dir)?;
        let mut s = String::from("#!/bin/bash\n#SBATCH --job-name=glidewright-cfd\n");
        s += &format!("#SBATCH --array=0-{}\n", self.tasks - 1);
        s += &format!("#SBATCH --cpus-per-task={}\n", self.cpus_per_task);
        s += &format!("#SBATCH --output={}/task-%a.log\n", dir.display());
        if let Some(p) = &self.partition {
            s += &format!("#SBATCH --partition={p}\n");
        }
        if let Some(t) = &self.time {
            s += &format!("#SBATCH --time={t}\n");
        }
        // A task that is requeued or rerun resumes its own slice: the runner is resumable.
        s += &format!(
            "exec {} cfd batch --manifest {} --out {}/tasks/$SLURM_ARRAY_TASK_ID \\\n  --workers {} --slice $SLURM_ARRAY_TASK_ID/{}\n",
            quoted(&self.binary),
            quoted(&self.manifest),
            quoted(&self.out),
            self.cpus_per_task,
            self.tasks
        );
        let path = dir.join("array.sh");
        std::fs::write(&path, s)?;
        Ok(path)
    }
}

/// Fails, before anything is written, where the machine has no Slurm to submit to.
pub fn check_available() -> Result<()> {
    match Command::new("sbatch").arg("--version").output() {
        Ok(out) if out.status.success() => Ok(()),
        Ok(out) => bail!(
            "Slurm's sbatch does not run here ('sbatch --version': {}); install Slurm's client or use `cfd batch`",
            String::from_utf8_lossy(&out.stderr).trim()
        ),
        Err(e) => bail!("no Slurm on this machine: cannot run sbatch ({e}); install Slurm's client or use `cfd batch`"),
    }
}

/// The job id `sbatch --parsable` printed (`id` or `id;cluster`).
fn job_id(stdout: &[u8]) -> Result<String> {
    let id = String::from_utf8_lossy(stdout).trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        bail!("sbatch printed no job id: '{id}'");
    }
    Ok(id)
}

/// `sbatch --parsable`: the job id.
pub fn submit(script: &Path) -> Result<String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .arg(script)
        .output()
        .context("cannot run sbatch (is Slurm installed and SLURM_CONF set?)")?;
    if !out.status.success() {
        bail!("sbatch refused the array: {}", String::from_utf8_lossy(&out.stderr).trim());
    }
    job_id(&out.stdout)
}

/// `sbatch --parsable --wait`: submits and returns once every task has ended, with the job id.
/// Slurm itself waits; its exit code (the highest of the tasks') is not read here, since
/// [`task_states`] says which task ended how.
pub fn submit_and_wait(script: &Path) -> Result<String> {
    let out = Command::new("sbatch")
        .args(["--parsable", "--wait"])
        .arg(script)
        .output()
        .context("cannot run sbatch (is Slurm installed and SLURM_CONF set?)")?;
    // A refused submission prints no id; a finished array whose tasks failed prints one.
    job_id(&out.stdout)
        .map_err(|_| anyhow::anyhow!("sbatch refused the array: {}", String::from_utf8_lossy(&out.stderr).trim()))
}

/// How one array task ended, as Slurm records it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct TaskState {
    /// The array index.
    pub task: usize,
    /// Slurm's job state: COMPLETED, FAILED, TIMEOUT, OUT_OF_MEMORY, CANCELLED, NODE_FAIL, ...
    pub state: String,
    /// `exit:signal`, as Slurm writes it.
    pub exit_code: String,
}

impl TaskState {
    /// Whether the task ran to its end and exited 0.
    pub fn completed(&self) -> bool {
        self.state == "COMPLETED"
    }
}

/// The tasks' end states: from `sacct` (the accounting database, which outlives the job), or,
/// where the cluster keeps no accounting, from the controller's memory (`scontrol show job`,
/// which holds a finished job for `MinJobAge`, 300 s by default).
pub fn task_states(job: &str) -> Result<Vec<TaskState>> {
    let sacct = Command::new("sacct")
        .args(["-j", job, "-X", "-n", "-P", "-o", "JobID,State,ExitCode"])
        .output()
        .context("cannot run sacct")?;
    if sacct.status.success() {
        return Ok(parse_sacct(&String::from_utf8_lossy(&sacct.stdout), job));
    }
    let why = String::from_utf8_lossy(&sacct.stdout).to_string() + &String::from_utf8_lossy(&sacct.stderr);
    if !why.contains("accounting storage is disabled") {
        bail!("sacct cannot say how the tasks ended: {}", why.trim());
    }
    let scontrol = Command::new("scontrol").args(["-o", "show", "job", job]).output().context("cannot run scontrol")?;
    if !scontrol.status.success() {
        bail!(
            "this cluster keeps no accounting (sacct) and its controller no longer holds job {job}: {}",
            String::from_utf8_lossy(&scontrol.stderr).trim()
        );
    }
    Ok(parse_scontrol(&String::from_utf8_lossy(&scontrol.stdout)))
}

/// `sacct -X -n -P -o JobID,State,ExitCode` lines: `123_4|FAILED|3:0`. A state with a reason
/// (`CANCELLED by 0`) keeps its first word; lines of other jobs or not yet split arrays
/// (`123_[5-7]`, still pending) are left out.
fn parse_sacct(text: &str, job: &str) -> Vec<TaskState> {
    let mut v: Vec<TaskState> = text
        .lines()
        .filter_map(|line| {
            let mut f = line.trim().split('|');
            let (id, state, exit) = (f.next()?, f.next()?, f.next()?);
            let task = id.strip_prefix(job)?.strip_prefix('_')?.parse().ok()?;
            Some(TaskState { task, state: state.split_whitespace().next()?.to_string(), exit_code: exit.to_string() })
        })
        .collect();
    v.sort_by_key(|t| t.task);
    v
}

/// `scontrol -o show job` records, one line per task: `... ArrayTaskId=1 JobState=FAILED ...
/// ExitCode=3:0 ...`.
fn parse_scontrol(text: &str) -> Vec<TaskState> {
    let mut v: Vec<TaskState> = text
        .lines()
        .filter_map(|line| {
            let field = |key: &str| line.split_whitespace().find_map(|kv| kv.strip_prefix(key));
            Some(TaskState {
                task: field("ArrayTaskId=")?.parse().ok()?,
                state: field("JobState=")?.to_string(),
                exit_code: field("ExitCode=")?.to_string(),
            })
        })
        .collect();
    v.sort_by_key(|t| t.task);
    v
}

/// Tasks that left no rows, with their log: what to look at after a merge.
pub fn silent_tasks(array: &ArrayJob) -> Vec<String> {
    array
        .task_dirs()
        .iter()
        .enumerate()
        .filter(|(_, d)| !d.join("cfd.csv").exists() && !d.join("failures.csv").exists())
        .map(|(i, _)| array.task_log(i).display().to_string())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sacct_lines_give_each_task_of_the_job_its_state() {
        // `sacct -j 812 -X -n -P -o JobID,State,ExitCode` on a cluster with accounting.
        let text = "812_1|FAILED|3:0\n812_0|COMPLETED|0:0\n812_2|CANCELLED by 0|0:15\n812_[3-4]|PENDING|0:0\n8120_0|COMPLETED|0:0\n";
        let states = parse_sacct(text, "812");
        let short: Vec<(usize, &str, &str)> =
            states.iter().map(|t| (t.task, t.state.as_str(), t.exit_code.as_str())).collect();
        assert_eq!(short, [(0, "COMPLETED", "0:0"), (1, "FAILED", "3:0"), (2, "CANCELLED", "0:15")]);
        assert!(states[0].completed() && !states[1].completed());
    }

    #[test]
    fn scontrol_records_give_each_task_its_state() {
        // slurm-wlm 22.05's `scontrol -o show job 1`, cut to the fields read.
        let text =
            "JobId=3 ArrayJobId=1 ArrayTaskId=1 JobName=a.sh JobState=FAILED Reason=NonZeroExitCode ExitCode=3:0\n\
                    JobId=1 ArrayJobId=1 ArrayTaskId=2 JobName=a.sh JobState=COMPLETED Reason=None ExitCode=0:0\n";
        let states = parse_scontrol(text);
        assert_eq!(
            states.iter().map(|t| (t.task, t.state.as_str())).collect::<Vec<_>>(),
            [(1, "FAILED"), (2, "COMPLETED")]
        );
        assert_eq!(states[0].exit_code, "3:0");
    }
}
