//! Solved cases kept for people to open (`--keep DIR` on `cfd run`, `cfd batch`,
//! `cfd reproduce` and `verify`; the transition study's `--keep`): each solved angle becomes an
//! OpenFOAM case folder of its own, `DIR/<hull>/<aoa>deg/`, with the mesh, the fields the
//! settling stop wrote (`stopAt writeNow`), the coefficient history and logs, the empty
//! `case.foam` ParaView opens it by, and an `Allrun` that reruns the solve as it was run.
//!
//! A kept case is a copy, not the working case: the runner goes on solving the next angle in
//! its own folder (which a warm start or a retry changes), so each angle's copy holds the
//! fields and dictionaries of its own solve.

use std::path::{Path, PathBuf};

use crate::run::CfdError;

/// The script each kept case carries. simpleFoam in serial is deterministic, so a rerun on
/// the same OpenFOAM repeats the kept run's coefficient history line for line; it runs to the
/// controlDict's `endTime` (the run's iteration limit) instead of stopping where the
/// coefficients settled.
pub const ALLRUN: &str = r#"#!/bin/sh
# Reruns this case's solve as Glidewright ran it: simpleFoam from 0/ on the kept mesh, with the
# kept system/ and constant/ dictionaries. Glidewright stopped the solver once the coefficients
# settled (postProcessing/forceCoeffs1/0/coefficient.dat, log.simpleFoam.*); this runs on to
# the controlDict's endTime. The kept solution's time folder is replaced by the rerun's.
# To remesh too: blockMesh && snappyHexMesh -overwrite, then renumberMesh -overwrite where the
# run's pipeline is 2 or later (system/ holds their dictionaries).
cd "${0%/*}" || exit 1
# Debian's OpenFOAM needs WM_PROJECT_DIR; a loaded OpenFOAM environment keeps its own.
: "${WM_PROJECT_DIR:=/usr/share/openfoam}"
export WM_PROJECT_DIR
for t in [1-9]*; do [ -d "$t" ] && rm -rf "$t"; done
rm -rf postProcessing
simpleFoam > log.simpleFoam.Allrun 2>&1
"#;

/// Where solved cases are kept: a folder that was empty or absent when the run started.
#[derive(Clone, Debug)]
pub struct KeptCases {
    root: PathBuf,
}

impl KeptCases {
    /// Takes `root` for kept cases, creating it. A folder that exists and is not empty is
    /// refused before any work starts: a kept case is never written over another run's.
    pub fn new(root: &Path) -> Result<KeptCases, CfdError> {
        if root.exists() {
            let not_empty = match std::fs::read_dir(root) {
                Ok(mut entries) => entries.next().is_some(),
                Err(_) => true, // a file, or unreadable
            };
            if not_empty {
                return Err(CfdError::KeepNotEmpty(root.display().to_string()));
            }
        }
        std::fs::create_dir_all(root)?;
        Ok(KeptCases { root: root.to_path_buf() })
    }

    /// The folder a hull's angles are kept in. Characters a shell or ParaView would trip on
    /// become `-`.
    pub fn hull(&self, name: &str) -> PathBuf {
        let safe: String =
            name.chars().map(|c| if c.is_ascii_alphanumeric() || "._-".contains(c) { c } else { '-' }).collect();
        self.root.join(safe)
    }
}

/// The folder one angle of a hull is kept in.
pub fn angle_folder(hull: &Path, aoa_deg: f64) -> PathBuf {
    hull.join(format!("{aoa_deg}deg"))
}

/// Copies the case folder `case` (everything in it: mesh, dictionaries, `0/`, the written
/// time folder, `postProcessing/`, logs, `case.foam`) to `to`, replacing what was there, and
/// writes its `Allrun`.
pub fn save_case(case: &Path, to: &Path) -> std::io::Result<()> {
    fn copy_dir(from: &Path, to: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(to)?;
        for entry in std::fs::read_dir(from)? {
            let path = entry?.path();
            let target = to.join(path.file_name().expect("entries have names"));
            if path.is_dir() {
                copy_dir(&path, &target)?;
            } else {
                std::fs::copy(&path, &target)?;
            }
        }
        Ok(())
    }
    if to.exists() {
        std::fs::remove_dir_all(to)?;
    }
    copy_dir(case, to)?;
    let allrun = to.join("Allrun");
    std::fs::write(&allrun, ALLRUN)?;
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&allrun, std::fs::Permissions::from_mode(0o755))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_that_is_not_empty_is_refused_and_an_empty_one_taken() {
        let tmp = tempfile::tempdir().unwrap();
        std::fs::write(tmp.path().join("old-run"), "x").unwrap();
        let err = KeptCases::new(tmp.path()).unwrap_err().to_string();
        assert!(err.contains("exists and is not empty"), "{err}");
        let empty = tmp.path().join("empty");
        std::fs::create_dir(&empty).unwrap();
        assert!(KeptCases::new(&empty).is_ok());
        let kept = KeptCases::new(&tmp.path().join("new/deeper")).unwrap();
        assert_eq!(kept.hull("optimum:9 (copy)"), tmp.path().join("new/deeper/optimum-9--copy-"));
    }

    #[test]
    fn a_saved_case_is_a_copy_with_its_allrun() {
        let tmp = tempfile::tempdir().unwrap();
        let case = tmp.path().join("case");
        std::fs::create_dir_all(case.join("constant/polyMesh")).unwrap();
        std::fs::write(case.join("constant/polyMesh/points"), "p").unwrap();
        std::fs::write(case.join("case.foam"), "").unwrap();
        let to = angle_folder(&tmp.path().join("kept/hull"), 5.0);
        save_case(&case, &to).unwrap();
        assert_eq!(std::fs::read_to_string(to.join("constant/polyMesh/points")).unwrap(), "p");
        assert!(to.join("case.foam").exists());
        use std::os::unix::fs::PermissionsExt;
        assert_eq!(std::fs::metadata(to.join("Allrun")).unwrap().permissions().mode() & 0o111, 0o111);
        assert!(to.ends_with("hull/5deg"));
    }
}
