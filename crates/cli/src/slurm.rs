//! `glidewright cfd slurm`: the batch runner as a Slurm job array. Slurm schedules; each array
//! task runs the same resumable runner on its slice of the manifest into its own folder, and the
//! runner's merge joins them. Nothing here schedules anything itself.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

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
    let id = String::from_utf8_lossy(&out.stdout).trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        bail!("sbatch printed no job id: '{id}'");
    }
    Ok(id)
}

/// Polls `squeue` until no task of the job is pending or running.
pub fn wait_for(job: &str) -> Result<()> {
    let mut failures = 0;
    loop {
        let out =
            Command::new("squeue").args(["-h", "-j", job, "-o", "%i %T"]).output().context("cannot run squeue")?;
        let stderr = String::from_utf8_lossy(&out.stderr);
        if out.status.success() {
            failures = 0;
            if String::from_utf8_lossy(&out.stdout).trim().is_empty() {
                return Ok(());
            }
        } else if stderr.contains("Invalid job id") {
            // Purged from the controller: long finished.
            return Ok(());
        } else {
            failures += 1;
            if failures >= 20 {
                bail!("squeue keeps failing: {}", stderr.trim());
            }
        }
        std::thread::sleep(Duration::from_millis(500));
    }
}

/// Tasks that left no rows, with their log: what to look at after a merge.
pub fn silent_tasks(array: &ArrayJob) -> Vec<String> {
    array
        .task_dirs()
        .iter()
        .enumerate()
        .filter(|(_, d)| !d.join("cfd.csv").exists() && !d.join("failures.csv").exists())
        .map(|(i, _)| array.out.join("slurm").join(format!("task-{i}.log")).display().to_string())
        .collect()
}
