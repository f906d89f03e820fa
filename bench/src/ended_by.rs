//! Why a flight ended: one variant per way out of the plant loop and the bench, written into
//! reports as the same short strings a reader greps for (`"end condition"`, `"crash"`, ...).
//!
//! ```
//! use tunnel_bench::ended_by::EndedBy;
//!
//! assert_eq!(EndedBy::EndCondition.to_string(), "end condition");
//! let lost = EndedBy::ExecutiveLost("exit status: 1".into());
//! assert_eq!(lost.to_string(), "executive lost (exit status: 1)");
//! assert_eq!("executive lost (exit status: 1)".parse::<EndedBy>(), Ok(lost));
//! assert_eq!(serde_json::to_string(&EndedBy::Signal).unwrap(), r#""signal""#);
//! ```

use core::fmt;
use core::str::FromStr;

/// Why a flight ended.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum EndedBy {
    /// The simulated-time limit (`--max-time`) passed first.
    #[default]
    TimeLimit,
    /// SIGINT or SIGTERM stopped the flight.
    Signal,
    /// Lock-step: no executive answered the first scan within the start-up timeout.
    NoExecutiveAnswered,
    /// The airframe touched a wall.
    Crash,
    /// The course's end condition (distance or laps) was reached.
    EndCondition,
    /// The executive's process exited mid-flight (its exit status).
    ExecutiveLost(String),
    /// Flown without an axis, the vehicle turned round: it came
    /// [`REVERSAL_M`](crate::net_progress::REVERSAL_M) back from the furthest point it
    /// reached along its start heading.
    TurnedBack,
    /// The vehicle came to rest before a wall and stayed there
    /// ([`WallStop`](crate::wall_stop::WallStop)): a dead end.
    StoppedBeforeWall,
}

const TIME_LIMIT: &str = "time limit";
const SIGNAL: &str = "signal";
const NO_EXECUTIVE: &str = "no executive answered";
const CRASH: &str = "crash";
const END_CONDITION: &str = "end condition";
const EXECUTIVE_LOST: &str = "executive lost (";
const TURNED_BACK: &str = "turned back";
const STOPPED_BEFORE_WALL: &str = "stopped before a wall";

impl fmt::Display for EndedBy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EndedBy::TimeLimit => f.write_str(TIME_LIMIT),
            EndedBy::Signal => f.write_str(SIGNAL),
            EndedBy::NoExecutiveAnswered => f.write_str(NO_EXECUTIVE),
            EndedBy::Crash => f.write_str(CRASH),
            EndedBy::EndCondition => f.write_str(END_CONDITION),
            EndedBy::ExecutiveLost(status) => write!(f, "{EXECUTIVE_LOST}{status})"),
            EndedBy::TurnedBack => f.write_str(TURNED_BACK),
            EndedBy::StoppedBeforeWall => f.write_str(STOPPED_BEFORE_WALL),
        }
    }
}

/// A string that names no way a flight ends.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown end of flight {0:?}")]
pub struct UnknownEnd(pub String);

impl FromStr for EndedBy {
    type Err = UnknownEnd;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s {
            TIME_LIMIT => EndedBy::TimeLimit,
            SIGNAL => EndedBy::Signal,
            NO_EXECUTIVE => EndedBy::NoExecutiveAnswered,
            CRASH => EndedBy::Crash,
            END_CONDITION => EndedBy::EndCondition,
            TURNED_BACK => EndedBy::TurnedBack,
            STOPPED_BEFORE_WALL => EndedBy::StoppedBeforeWall,
            _ => match s
                .strip_prefix(EXECUTIVE_LOST)
                .and_then(|r| r.strip_suffix(')'))
            {
                Some(status) => EndedBy::ExecutiveLost(status.to_string()),
                None => return Err(UnknownEnd(s.to_string())),
            },
        })
    }
}

impl serde::Serialize for EndedBy {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for EndedBy {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_end_reads_back_as_itself() {
        for e in [
            EndedBy::TimeLimit,
            EndedBy::Signal,
            EndedBy::NoExecutiveAnswered,
            EndedBy::Crash,
            EndedBy::EndCondition,
            EndedBy::ExecutiveLost("signal: 9 (SIGKILL)".into()),
            EndedBy::TurnedBack,
            EndedBy::StoppedBeforeWall,
        ] {
            assert_eq!(e.to_string().parse::<EndedBy>(), Ok(e.clone()), "{e}");
        }
    }
}
