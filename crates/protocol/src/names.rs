//! Every word of the protocol a person reads or types, spelled once: the commands, their
//! results, the results of a set and the glider's states. The CLI, the page, the simulator
//! and telemetry output all use these names; the wire carries the codes.

use alloc::string::String;

use crate::message::{CommandKind, CommandResult, GliderState, ParamResult};

/// A name that is none of the words of its kind.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownName {
    /// What kind of word was asked for (`command`, `state`, ...).
    pub kind: &'static str,
    /// What was given.
    pub name: String,
    /// The words of that kind.
    pub known: &'static [&'static str],
}

impl core::fmt::Display for UnknownName {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "no {} is called `{}` (", self.kind, self.name)?;
        for (i, k) in self.known.iter().enumerate() {
            write!(f, "{}{k}", if i == 0 { "" } else { ", " })?;
        }
        f.write_str(")")
    }
}

impl core::error::Error for UnknownName {}

/// `ALL`, `NAMES`, `name`, the wire-code lookup, `Display` and `FromStr` for a fieldless enum.
macro_rules! words {
    ($ty:ident, $kind:literal, [$($variant:ident => $name:literal),+ $(,)?]) => {
        impl $ty {
            /// Every variant, in the order of the wire codes.
            pub const ALL: &'static [$ty] = &[$($ty::$variant),+];
            /// Their names, in the order of [`Self::ALL`].
            pub const NAMES: &'static [&'static str] = &[$($name),+];

            /// Its one name (the CLI's, the page's, telemetry output's).
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }

            /// The variant whose wire code is `code`.
            pub(crate) fn from_code(code: u8) -> Option<$ty> {
                Self::ALL.iter().copied().find(|v| *v as u8 == code)
            }
        }

        impl core::fmt::Display for $ty {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl core::str::FromStr for $ty {
            type Err = UnknownName;

            fn from_str(s: &str) -> Result<$ty, UnknownName> {
                Self::ALL
                    .iter()
                    .copied()
                    .find(|v| v.name() == s)
                    .ok_or_else(|| UnknownName { kind: $kind, name: s.into(), known: Self::NAMES })
            }
        }
    };
}

words!(CommandKind, "command", [StartDive => "start-dive", Abort => "abort", HomeShifter => "home-shifter", ZeroDepth => "zero-depth", SaveParams => "save"]);
words!(CommandResult, "command result", [Accepted => "accepted", Rejected => "rejected", Unsupported => "unsupported"]);

impl CommandKind {
    /// When a glider takes the command, in words for a person: what a [`CommandResult::Rejected`]
    /// means (docs/protocol.md, "Command").
    pub fn when_taken(self) -> &'static str {
        match self {
            CommandKind::StartDive => "a dive starts only from rest at the surface: idle, or surfaced after an abort, not while homing or diving",
            CommandKind::Abort => "an abort is always taken",
            CommandKind::HomeShifter => "the shifter is homed only from rest at the surface (or while it is homing already)",
            CommandKind::ZeroDepth => "depth is zeroed only when no dive runs (at the surface)",
            CommandKind::SaveParams => "parameters are saved only when no dive runs (a write to the glider's memory would stall its control loop)",
        }
    }
}
words!(ParamResult, "set result", [
    Accepted => "accepted",
    OutOfRange => "out-of-range",
    ReadOnly => "read-only",
    UnknownParam => "unknown-param",
]);
words!(GliderState, "state", [
    Idle => "idle",
    Descending => "descending",
    Pumping => "pumping",
    Ascending => "ascending",
    Surfaced => "surfaced",
    Aborted => "aborted",
    Homing => "homing",
]);

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::string::ToString;

    #[test]
    fn every_name_parses_back_and_every_code_round_trips() {
        for &k in CommandKind::ALL {
            assert_eq!(k.name().parse::<CommandKind>(), Ok(k));
            assert_eq!(CommandKind::from_code(k as u8), Some(k));
        }
        for &s in GliderState::ALL {
            assert_eq!(s.to_string().parse::<GliderState>(), Ok(s));
            assert_eq!(GliderState::from_code(s as u8), Some(s));
        }
        for &r in ParamResult::ALL {
            assert_eq!(r.name().parse::<ParamResult>(), Ok(r));
        }
        for &r in CommandResult::ALL {
            assert_eq!(r.name().parse::<CommandResult>(), Ok(r));
        }
        assert_eq!(CommandKind::from_code(0), None);
        let e = "home".parse::<CommandKind>().unwrap_err();
        assert_eq!(e.to_string(), "no command is called `home` (start-dive, abort, home-shifter, zero-depth, save)");
    }
}
