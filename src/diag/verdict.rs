//! What the diagnosis can conclude: one list of names, used by the verdict, the alarms,
//! `/diagnostics` and `summary.json`.

use serde::{Deserialize, Serialize};

/// The diagnosis of a window of signal. The names (kebab-case) are the strings of
/// `summary.json`, the alarm's `verdict` and the simulator's `fault.kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    #[default]
    Good,
    InnerLocalized,
    OuterLocalized,
    InnerExtended,
    /// a rolling element's spall: 2 x BSF in the envelope, modulated at the cage's rate
    BallLocalized,
    /// the signal departs clearly from a healthy machine's but matches no fault's
    /// signature: better said so than a wrong fault's name
    Abnormal,
    /// a local fault of a gear tooth (a crack or a spall): a once-per-revolution event in
    /// the gear's synchronous average
    GearTooth,
    /// the data could not be diagnosed (non-finite, stuck or clipped); never "good"
    InvalidData,
}

/// The alarm's `fault_class`: what kind of damage, without where.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultClass {
    None,
    Localized,
    Extended,
    /// nothing can be said of its kind (invalid data, or an abnormality without a name)
    Unknown,
}

impl Verdict {
    pub const ALL: [Verdict; 8] = [
        Verdict::Good,
        Verdict::InnerLocalized,
        Verdict::OuterLocalized,
        Verdict::InnerExtended,
        Verdict::BallLocalized,
        Verdict::Abnormal,
        Verdict::GearTooth,
        Verdict::InvalidData,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Good => "good",
            Verdict::InnerLocalized => "inner-localized",
            Verdict::OuterLocalized => "outer-localized",
            Verdict::InnerExtended => "inner-extended",
            Verdict::BallLocalized => "ball-localized",
            Verdict::Abnormal => "abnormal",
            Verdict::GearTooth => "gear-tooth",
            Verdict::InvalidData => "invalid-data",
        }
    }

    /// The verdict of a name (`summary.json`, an alarm, a recorded fault kind; `none` is a
    /// good rig, both tooth faults are `gear-tooth`).
    pub fn from_name(name: &str) -> Option<Verdict> {
        match name {
            "none" => return Some(Verdict::Good),
            "tooth-crack" | "tooth-spall" => return Some(Verdict::GearTooth),
            _ => {}
        }
        Verdict::ALL.into_iter().find(|v| v.as_str() == name)
    }

    pub fn class(self) -> FaultClass {
        match self {
            Verdict::Good => FaultClass::None,
            Verdict::InnerLocalized
            | Verdict::OuterLocalized
            | Verdict::BallLocalized
            | Verdict::GearTooth => FaultClass::Localized,
            Verdict::InnerExtended => FaultClass::Extended,
            Verdict::InvalidData | Verdict::Abnormal => FaultClass::Unknown,
        }
    }

    /// A fault (not good, not invalid data, not an abnormality without a name).
    pub fn is_fault(self) -> bool {
        !matches!(
            self,
            Verdict::Good | Verdict::InvalidData | Verdict::Abnormal
        )
    }

    /// A fault of a bearing.
    pub fn is_bearing(self) -> bool {
        self.is_fault() && self != Verdict::GearTooth
    }

    /// Rank for the top-level verdict of several findings: a cracked or spalled tooth can
    /// break off, a localized bearing spall spreads, an extended fault is already spread;
    /// any fault outranks data that could not be analysed, which outranks good.
    pub fn severity(self) -> u8 {
        match self {
            Verdict::Good => 0,
            Verdict::InvalidData => 1,
            Verdict::Abnormal => 2,
            Verdict::InnerExtended => 3,
            Verdict::InnerLocalized | Verdict::OuterLocalized | Verdict::BallLocalized => 4,
            Verdict::GearTooth => 5,
        }
    }

    /// The level of an alarm (and of /diagnostics) carrying this verdict.
    pub fn alarm_level(self) -> u8 {
        use crate::msgs::BearingAlarm;
        match self {
            Verdict::Good => BearingAlarm::OK,
            Verdict::InvalidData | Verdict::Abnormal => BearingAlarm::WARN,
            _ => BearingAlarm::ERROR,
        }
    }
}

impl FaultClass {
    pub fn as_str(self) -> &'static str {
        match self {
            FaultClass::None => "none",
            FaultClass::Localized => "localized",
            FaultClass::Extended => "extended",
            FaultClass::Unknown => "unknown",
        }
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_agree_with_serde_and_the_fault_kinds() {
        for v in Verdict::ALL {
            let json = serde_json::to_string(&v).unwrap_or_default();
            assert_eq!(json, format!("\"{}\"", v.as_str()));
            assert_eq!(Verdict::from_name(v.as_str()), Some(v));
        }
        assert_eq!(Verdict::from_name("gear-crack"), None);
        assert_eq!(Verdict::from_name("tooth-crack"), Some(Verdict::GearTooth));
        assert_eq!(Verdict::from_name("tooth-spall"), Some(Verdict::GearTooth));
        assert!(Verdict::GearTooth.severity() > Verdict::InnerLocalized.severity());
        assert!(!Verdict::GearTooth.is_bearing() && Verdict::InnerExtended.is_bearing());
    }
}
