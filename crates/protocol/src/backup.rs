//! Parameter backups: a glider's settings as a file for people (`glidewright-params/1`), and the
//! plan of restoring one onto a glider, line by line, before anything is sent.
//!
//! A restore never sends what the table refuses, and says so for each line: a parameter the
//! file names but the table does not (another firmware's), one that is read-only, a value out
//! of its range, one the file leaves out. What is sent is only the lines whose value differs
//! from the glider's ([`RestorePlan::sends`]); the caller shows the plan and asks first.

use alloc::collections::BTreeMap;
use alloc::string::{String, ToString};
use alloc::vec::Vec;

use crate::params::{ParamError, ParamSpec, PARAMS};

/// The format tag of a backup file.
pub const BACKUP_FORMAT: &str = "glidewright-params/1";

/// A backup file's contents: the writable parameters by name, and the firmware they came from.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParamBackup {
    /// Always [`BACKUP_FORMAT`].
    pub format: String,
    /// The firmware that held them (its Hello's version string).
    pub firmware: String,
    /// Each writable parameter's value, by name.
    pub params: BTreeMap<String, f32>,
}

impl ParamBackup {
    /// The writable parameters of `values` (the table in order, each with the glider's value
    /// where known) held by `firmware`; read-only ones and unknown values are left out.
    pub fn of<'a>(firmware: &str, values: impl Iterator<Item = (&'a ParamSpec, Option<f32>)>) -> ParamBackup {
        ParamBackup {
            format: BACKUP_FORMAT.into(),
            firmware: firmware.into(),
            params: values
                .filter(|(spec, _)| !spec.read_only)
                .filter_map(|(spec, v)| Some((spec.name.to_string(), v?)))
                .collect(),
        }
    }
}

/// What restoring one parameter would do.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case", tag = "kind"))]
pub enum RestoreStatus {
    /// The file's value differs from the glider's: it is sent.
    Change,
    /// The glider holds the file's value already.
    Same,
    /// The table has no parameter of this name (a file of another firmware): not sent.
    Unknown,
    /// The parameter is read-only: not sent.
    ReadOnly,
    /// The table refuses the file's value: not sent.
    Refused {
        /// Why.
        error: ParamError,
    },
    /// The file leaves this writable parameter out: the glider keeps its value.
    NotInFile,
}

/// One line of a restore plan.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RestoreLine {
    /// The parameter's name (as the file spells it, for an unknown one).
    pub name: String,
    /// Its unit ("" for an unknown one).
    pub unit: &'static str,
    /// The glider's value now, where known.
    pub current: Option<f32>,
    /// The file's value, where it has one.
    pub restored: Option<f32>,
    /// What the restore does with it.
    pub status: RestoreStatus,
    /// Why it is not sent as the file says, in words (none for a change or no change).
    pub reason: Option<String>,
}

/// What restoring a backup onto a glider would do: one line per parameter of the table and per
/// unknown name in the file, in table order (unknown names after).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RestorePlan {
    /// The firmware the file came from.
    pub firmware: String,
    /// Every line.
    pub lines: Vec<RestoreLine>,
}

impl RestorePlan {
    /// The sets the restore makes: the changed lines, name and value.
    pub fn sends(&self) -> impl Iterator<Item = (&str, f32)> {
        self.lines
            .iter()
            .filter(|l| l.status == RestoreStatus::Change)
            .filter_map(|l| Some((l.name.as_str(), l.restored?)))
    }

    /// Lines that cannot be restored as the file says (unknown, read-only, refused).
    pub fn problems(&self) -> usize {
        self.lines
            .iter()
            .filter(|l| {
                matches!(l.status, RestoreStatus::Unknown | RestoreStatus::ReadOnly | RestoreStatus::Refused { .. })
            })
            .count()
    }
}

/// Why a file is not a backup this build restores.
#[derive(Clone, Debug, PartialEq)]
pub struct NotABackup(pub String);

impl core::fmt::Display for NotABackup {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}

/// The plan of restoring `backup` onto a glider whose table values are `current` (in table
/// order, as [`crate::Host::values`] gives them).
pub fn plan_restore<'a>(
    backup: &ParamBackup,
    current: impl Iterator<Item = (&'a ParamSpec, Option<f32>)>,
) -> Result<RestorePlan, NotABackup> {
    if backup.format != BACKUP_FORMAT {
        return Err(NotABackup(alloc::format!(
            "the file's format is \"{}\"; this build restores \"{BACKUP_FORMAT}\"",
            backup.format
        )));
    }
    let mut lines: Vec<RestoreLine> = current
        .map(|(spec, now)| {
            let restored = backup.params.get(spec.name).copied();
            let status = match restored {
                _ if spec.read_only && restored.is_some() => RestoreStatus::ReadOnly,
                None => RestoreStatus::NotInFile,
                Some(v) => match spec.check(v) {
                    Err(error) => RestoreStatus::Refused { error },
                    Ok(()) if now.is_some_and(|n| n.to_bits() == v.to_bits()) => RestoreStatus::Same,
                    Ok(()) => RestoreStatus::Change,
                },
            };
            let reason = match status {
                RestoreStatus::Refused { error } => Some(alloc::format!("not sent: {error}")),
                RestoreStatus::ReadOnly => Some("not sent: read-only, the glider's own".into()),
                RestoreStatus::NotInFile => Some("not in the file: the glider keeps its value".into()),
                _ => None,
            };
            RestoreLine { name: spec.name.into(), unit: spec.unit, current: now, restored, status, reason }
        })
        .filter(|l| !(l.status == RestoreStatus::NotInFile && PARAMS.iter().any(|s| s.name == l.name && s.read_only)))
        .collect();
    for (name, &v) in &backup.params {
        if !PARAMS.iter().any(|s| s.name == name) {
            lines.push(RestoreLine {
                name: name.clone(),
                unit: "",
                current: None,
                restored: Some(v),
                status: RestoreStatus::Unknown,
                reason: Some("not sent: this glider's firmware has no such parameter".into()),
            });
        }
    }
    Ok(RestorePlan { firmware: backup.firmware.clone(), lines })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::param;

    fn glider() -> Vec<(&'static ParamSpec, Option<f32>)> {
        PARAMS.iter().map(|s| (s, Some(s.default))).collect()
    }

    #[test]
    fn a_backup_restores_onto_the_glider_it_came_from_as_no_change() {
        let b = ParamBackup::of("1.0-sim", glider().into_iter());
        assert!(!b.params.contains_key("firmware_version"), "read-only ones are not backed up");
        let plan = plan_restore(&b, glider().into_iter()).unwrap();
        assert_eq!(plan.sends().count(), 0);
        assert_eq!(plan.problems(), 0);
        assert!(plan.lines.iter().all(|l| l.status == RestoreStatus::Same), "{:?}", plan.lines);
    }

    #[test]
    fn each_kind_of_bad_line_is_said_and_never_sent() {
        let mut b = ParamBackup::of("1.0-sim", glider().into_iter());
        b.params.insert("dive_depth_m".into(), 3.0); // a change
        b.params.insert("shifter_mm".into(), 500.0); // out of range
        b.params.insert("dive_cycles".into(), 2.5); // not whole
        b.params.insert("firmware_version".into(), 9.0); // read-only
        b.params.insert("warp_drive".into(), 1.0); // another firmware's
        b.params.remove("roll_deg"); // left out
        let plan = plan_restore(&b, glider().into_iter()).unwrap();
        let status = |n: &str| plan.lines.iter().find(|l| l.name == n).unwrap().status;
        assert_eq!(status("dive_depth_m"), RestoreStatus::Change);
        assert_eq!(
            status("shifter_mm"),
            RestoreStatus::Refused { error: ParamError::OutOfRange { min: 0.0, max: 160.0 } }
        );
        assert_eq!(status("dive_cycles"), RestoreStatus::Refused { error: ParamError::NotInteger });
        assert_eq!(status("firmware_version"), RestoreStatus::ReadOnly);
        assert_eq!(status("warp_drive"), RestoreStatus::Unknown);
        assert_eq!(status("roll_deg"), RestoreStatus::NotInFile);
        assert_eq!(plan.sends().collect::<Vec<_>>(), [("dive_depth_m", 3.0)]);
        assert_eq!(plan.problems(), 4);
        assert!(param("dive_depth_m").is_some());
    }

    #[test]
    fn a_file_of_another_format_is_refused() {
        let mut b = ParamBackup::of("x", glider().into_iter());
        b.format = "betaflight-cli".into();
        assert!(plan_restore(&b, glider().into_iter()).unwrap_err().0.contains("betaflight-cli"));
    }
}
