//! `glidewright cfd slurm` on a real single-node Slurm cluster (Debian's slurm-wlm, started by
//! the test in a temporary folder, auth/none): a job array of real coarse OpenFOAM cases, merged.

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// slurmctld + slurmd in the foreground, stopped on drop.
struct LocalCluster {
    conf: PathBuf,
    daemons: Vec<Child>,
}

impl LocalCluster {
    fn start(dir: &Path) -> LocalCluster {
        let node = String::from_utf8(Command::new("hostname").arg("-s").output().unwrap().stdout).unwrap();
        let node = node.trim();
        let layout = String::from_utf8(
            Command::new("slurmd").arg("-C").output().expect("slurmd missing: run scripts/setup").stdout,
        )
        .unwrap();
        // "NodeName=vm CPUs=2 Boards=1 ... RealMemory=24105": keep what slurm.conf takes.
        let keep = ["CPUs", "SocketsPerBoard", "CoresPerSocket", "ThreadsPerCore", "RealMemory"];
        let hw: Vec<&str> =
            layout.split_whitespace().filter(|kv| keep.iter().any(|k| kv.starts_with(&format!("{k}=")))).collect();
        let port = 20000 + std::process::id() % 20000;
        let d = dir.display();
        let conf = dir.join("slurm.conf");
        std::fs::write(
            &conf,
            format!(
                "ClusterName=glidewright-test\nSlurmctldHost={node}(127.0.0.1)\nSlurmctldPort={port}\nSlurmdPort={}\n\
                 AuthType=auth/none\nCredType=cred/none\nSlurmUser=root\nSlurmdUser=root\n\
                 StateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\nSlurmctldPidFile={d}/ctld.pid\nSlurmdPidFile={d}/d.pid\n\
                 SlurmctldLogFile={d}/ctld.log\nSlurmdLogFile={d}/d.log\nProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n\
                 SelectType=select/cons_tres\nSelectTypeParameters=CR_CPU\nSchedulerParameters=batch_sched_delay=0\n\
                 MailProg=/bin/true\nAccountingStorageType=accounting_storage/none\nJobCompType=jobcomp/none\n\
                 JobAcctGatherType=jobacct_gather/none\nMpiDefault=none\nReturnToService=2\n\
                 NodeName={node} NodeAddr=127.0.0.1 {} State=UNKNOWN\nPartitionName=main Nodes={node} Default=YES MaxTime=INFINITE State=UP\n",
                port + 1,
                hw.join(" ")
            ),
        )
        .unwrap();
        for sub in ["state", "spool"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
        }
        let daemon = |name: &str| {
            Command::new(name)
                .args(["-D", "-f"])
                .arg(&conf)
                .env("SLURM_CONF", &conf)
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .spawn()
                .unwrap_or_else(|e| panic!("cannot start {name}: {e} (scripts/setup installs slurm-wlm)"))
        };
        let cluster = LocalCluster { daemons: vec![daemon("slurmctld"), daemon("slurmd")], conf };
        let start = Instant::now();
        loop {
            let state =
                Command::new("sinfo").args(["-h", "-N", "-o", "%t"]).env("SLURM_CONF", &cluster.conf).output().unwrap();
            if String::from_utf8_lossy(&state.stdout).trim() == "idle" {
                break;
            }
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "the node never came up: see {d}/ctld.log and {d}/d.log"
            );
            std::thread::sleep(Duration::from_millis(200));
        }
        cluster
    }
}

impl Drop for LocalCluster {
    fn drop(&mut self) {
        // Let lingering slurmstepd finish before the daemons go.
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(10)
            && Command::new("pgrep")
                .args(["-x", "slurmstepd"])
                .stdout(std::process::Stdio::null())
                .status()
                .map(|s| s.success())
                .unwrap_or(false)
        {
            std::thread::sleep(Duration::from_millis(200));
        }
        for d in &mut self.daemons {
            let _ = Command::new("kill").arg(d.id().to_string()).status();
            let _ = d.wait();
        }
    }
}

#[test]
fn a_job_array_of_real_cases_merges_into_one_set_of_rows() {
    let is_root = String::from_utf8(Command::new("id").arg("-u").output().unwrap().stdout).unwrap().trim() == "0";
    assert!(is_root, "the single-node Slurm test runs its daemons as root (as CI does)");
    let dir = tempfile::tempdir().unwrap();
    let cluster = LocalCluster::start(dir.path());

    let bumped =
        |k: usize| -> Vec<f64> { (0..glidewright_hull::PARAMS).map(|i| if i % k == 0 { 0.01 } else { 0.0 }).collect() };
    let manifest = serde_json::json!({
        "layout_version": glidewright_hull::LAYOUT_VERSION, "mesh_level": "coarse", "iterations": 30,
        "angles": [0.0, 8.0],
        "shapes": [
            {"id": "a", "source": "sample", "params": bumped(11)},
            {"id": "b", "source": "sample", "params": bumped(13)},
            {"id": "c", "source": "sample", "params": bumped(17)},
        ]
    });
    let manifest_path = dir.path().join("manifest.json");
    std::fs::write(&manifest_path, manifest.to_string()).unwrap();
    let out = dir.path().join("out");
    let run = Command::new(env!("CARGO_BIN_EXE_glidewright"))
        .args(["cfd", "slurm", "--tasks", "2", "--wait", "--manifest"])
        .arg(&manifest_path)
        .arg("--out")
        .arg(&out)
        .env("SLURM_CONF", &cluster.conf)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(!stderr.contains("left no rows"), "{stderr}");
    let summary: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(summary["rows_added"], 6, "{summary}");

    // Each task ran its own slice: shapes 0 and 2 in task 0, shape 1 in task 1.
    let ids = |path: PathBuf| -> Vec<String> {
        let mut reader = csv::Reader::from_path(path).unwrap();
        let mut v: Vec<String> = reader.records().map(|r| r.unwrap()).map(|r| format!("{}@{}", &r[0], &r[3])).collect();
        v.sort();
        v
    };
    assert_eq!(ids(out.join("tasks/0/cfd.csv")), ["a@0", "a@8", "c@0", "c@8"]);
    assert_eq!(ids(out.join("tasks/1/cfd.csv")), ["b@0", "b@8"]);
    assert_eq!(ids(out.join("cfd.csv")), ["a@0", "a@8", "b@0", "b@8", "c@0", "c@8"]);

    // The same array again through a binary whose task 1 dies: Slurm's record of each task's
    // end is what the command reports, and the rows already there stay, merged once.
    let real = env!("CARGO_BIN_EXE_glidewright");
    let flaky = dir.path().join("flaky-glidewright");
    std::fs::write(&flaky, format!("#!/bin/sh\ncase \"$*\" in *'--slice 1/2'*) exit 3;; esac\nexec '{real}' \"$@\"\n"))
        .unwrap();
    std::fs::set_permissions(&flaky, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let rerun = Command::new(real)
        .args(["cfd", "slurm", "--tasks", "2", "--wait", "--manifest"])
        .arg(&manifest_path)
        .arg("--out")
        .arg(&out)
        .arg("--binary")
        .arg(&flaky)
        .env("SLURM_CONF", &cluster.conf)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&rerun.stderr);
    assert!(!rerun.status.success(), "a failed task must fail the command: {stderr}");
    assert!(stderr.contains("1 of 2 tasks did not complete: task 1 FAILED (exit 3:0"), "{stderr}");
    let summary: serde_json::Value = serde_json::from_slice(&rerun.stdout).unwrap();
    assert_eq!(summary["rows_added"], 0, "{summary}");
    assert_eq!(summary["tasks"][0]["state"], "COMPLETED", "{summary}");
    assert_eq!(ids(out.join("cfd.csv")).len(), 6);
    drop(cluster);
}

#[test]
fn without_slurm_the_command_says_so_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = serde_json::json!({
        "layout_version": glidewright_hull::LAYOUT_VERSION, "mesh_level": "coarse", "iterations": 30,
        "angles": [0.0],
        "shapes": [{"id": "a", "source": "sample", "params": vec![0.0; glidewright_hull::PARAMS]}]
    });
    let manifest_path = dir.path().join("manifest.json");
    std::fs::write(&manifest_path, manifest.to_string()).unwrap();
    let empty_path = dir.path().join("bin");
    std::fs::create_dir(&empty_path).unwrap();
    let out = dir.path().join("out");
    let run = Command::new(env!("CARGO_BIN_EXE_glidewright"))
        .args(["cfd", "slurm", "--wait", "--manifest"])
        .arg(&manifest_path)
        .arg("--out")
        .arg(&out)
        .env("PATH", &empty_path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(stderr.contains("no Slurm on this machine"), "{stderr}");
    assert!(!out.exists(), "nothing is written before Slurm is found");
}
