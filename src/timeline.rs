//! The run's timeline, pure: the `[[event]]` tables of a configuration (and, live, a changed
//! parameter) as changes at exact sample indexes, each with the configuration in force from
//! it on. The sensor chain applies a change when the model reaches its sample; the stream
//! announces it with a new `RigState`; both come from here, so they cannot disagree.
//!
//! ```
//! use rigsim::{config::RigConfig, timeline};
//! let cfg = RigConfig::from_layers(None, &[
//!     "event=[{at_s = 2.5, set = {\"fault.kind\" = \"outer-localized\"}}]".into(),
//! ]).expect("a valid timeline");
//! let changes = timeline::events(&cfg).expect("valid");
//! assert_eq!(changes[0].sample_index, 120_000); // 2.5 s at 48 kHz
//! assert_eq!(changes[0].config.fault.onset_s, 2.5); // the fault starts with the event
//! ```

use crate::config::{ConfigError, RigConfig, flatten_keys};

/// The first sample at or after time `t_s` (sample n is at n / fs).
pub fn first_sample_at(t_s: f64, sample_rate_hz: f64) -> u64 {
    (t_s * sample_rate_hz - 1e-9).ceil().max(0.0) as u64
}

/// What made a change.
#[derive(Debug, Clone, PartialEq)]
pub enum Cause {
    /// the run's start (the configuration as given)
    Start,
    /// the config's `[[event]]` number k
    Event(usize),
    /// a live parameter change
    Parameter,
}

impl std::fmt::Display for Cause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Cause::Start => f.write_str("start"),
            Cause::Event(k) => write!(f, "event {k}"),
            Cause::Parameter => f.write_str("parameter"),
        }
    }
}

/// One change of a running rig.
#[derive(Debug, Clone, PartialEq)]
pub struct Change {
    /// the first sample the change holds for (its model time is sample_index / fs)
    pub sample_index: u64,
    pub cause: Cause,
    /// the keys set, as given
    pub set: Vec<(String, toml::Value)>,
    /// the configuration in force from `sample_index` on
    pub config: RigConfig,
}

/// The configuration in force after `set` takes effect at sample `sample_index` of a run
/// whose configuration was `before`. A new speed or load set point becomes a ramp from the
/// value at that instant at the drive's rate (it replaces the rest of any profile); the
/// changed profile starts at the change, since what came before is the run's past, not
/// the change's. A changed fault starts at the change (or at its own later
/// `fault.onset_s`).
pub fn change(
    before: &RigConfig,
    set: Vec<(String, toml::Value)>,
    sample_index: u64,
    cause: Cause,
) -> Result<Change, ConfigError> {
    let t_s = sample_index as f64 / before.daq.sample_rate_hz;
    let mut cfg = before.with_changes(&set, &cause.to_string())?;
    let sets = |k: &str| set.iter().any(|(key, _)| key == k);
    // a ramp from the value at the change to the new set point, as config points: only the
    // future, so that n changes hold O(n) points, not O(n^2) (the model keeps the history,
    // `Profile::continued_by`)
    let ramp = |p: crate::profile::Profile, target: f64, rate: f64| -> Vec<[f64; 2]> {
        let r = p.ramp_from(t_s, target, rate);
        r.since(t_s).iter().map(|&(t, v)| [t, v]).collect()
    };
    if sets("rig.shaft_speed_hz") {
        let (target, rate) = (cfg.rig.shaft_speed_hz, before.drive.speed_ramp_hz_per_s);
        cfg.rig.speed_profile_hz = ramp(before.speed_profile_hz()?, target, rate);
    }
    if sets("rig.load_torque_nm") {
        let (target, rate) = (cfg.rig.load_torque_nm, before.drive.load_ramp_nm_per_s);
        cfg.rig.load_profile_nm = ramp(before.load_profile_nm()?, target, rate);
    }
    if set.iter().any(|(k, _)| k.starts_with("fault.")) {
        cfg.fault.onset_s = cfg.fault.onset_s.max(t_s);
    }
    Ok(Change {
        sample_index,
        cause,
        set,
        config: cfg,
    })
}

/// The configuration's `[[event]]` tables as changes, in time order, each building on the
/// one before.
pub fn events(cfg: &RigConfig) -> Result<Vec<Change>, ConfigError> {
    Ok(events_or_stop(cfg, &crate::stop::Stop::new())?.unwrap_or_default())
}

/// [`events`], or None once `stop` is requested: thousands of events take seconds (each
/// change's configuration is checked whole), and a run that is told to stop then must.
pub fn events_or_stop(
    cfg: &RigConfig,
    stop: &crate::stop::Stop,
) -> Result<Option<Vec<Change>>, ConfigError> {
    let mut out: Vec<Change> = Vec::with_capacity(cfg.event.len());
    for (k, e) in cfg.event.iter().enumerate() {
        if k.is_multiple_of(16) && stop.is_requested() {
            return Ok(None);
        }
        let before = out.last().map_or(cfg, |c| &c.config);
        let set = flatten_keys("", &e.set, &|_| false);
        let index = first_sample_at(e.at_s, cfg.daq.sample_rate_hz);
        out.push(change(before, set, index, Cause::Event(k))?);
    }
    Ok(Some(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(over: &[&str]) -> Result<RigConfig, ConfigError> {
        let over: Vec<String> = over.iter().map(|s| s.to_string()).collect();
        RigConfig::from_layers(None, &over)
    }

    #[test]
    fn a_speed_event_becomes_a_ramp_and_a_fault_event_an_onset() {
        let c = cfg(&[
            "event=[{at_s = 1.0, set = {rig = {shaft_speed_hz = 14.0}}}, \
             {at_s = 3.0, set = {\"fault.kind\" = \"inner-extended\", \"fault.onset_s\" = 4.0}}]",
        ])
        .unwrap_or_else(|e| panic!("{e}"));
        let ch = events(&c).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(ch.len(), 2);
        assert_eq!(ch[0].sample_index, 48_000);
        assert_eq!(ch[0].cause.to_string(), "event 0");
        // from 10 Hz at 1 s, at the default 2 Hz/s: 14 Hz at 3 s
        assert_eq!(
            ch[0].config.rig.speed_profile_hz,
            vec![[1.0, 10.0], [3.0, 14.0]]
        );
        // the second builds on the first (a profile carries the future from the change that
        // set it), and its fault keeps its own later onset
        assert_eq!(
            ch[1].config.rig.speed_profile_hz,
            ch[0].config.rig.speed_profile_hz
        );
        assert_eq!(ch[1].config.fault.onset_s, 4.0);
        assert_eq!(ch[1].config.fault.kind.as_str(), "inner-extended");
    }

    #[test]
    fn n_changes_hold_the_list_once_and_o_n_profile_points() {
        // 3000 events: each change's configuration holds the list, once for all, and the
        // speed profile from its own instant on (the whole history each: 9 million points)
        let list: Vec<String> = (0..3000)
            .map(|k| {
                format!(
                    "{{at_s = {}, set = {{\"rig.shaft_speed_hz\" = {}}}}}",
                    0.01 * (k + 1) as f64,
                    10.0 + (k % 2) as f64
                )
            })
            .collect();
        let c = cfg(&[&format!("event=[{}]", list.join(", "))]).unwrap_or_else(|e| panic!("{e}"));
        let ch = events(&c).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(ch.len(), 3000);
        assert!(
            ch.iter()
                .all(|x| std::ptr::eq(x.config.event.as_ptr(), c.event.as_ptr())),
            "a copy of the list per change: n^2 memory"
        );
        let points: usize = ch.iter().map(|x| x.config.rig.speed_profile_hz.len()).sum();
        assert!(
            points <= 2 * ch.len(),
            "{points} profile points in all: n^2 memory"
        );
    }

    #[test]
    fn a_stop_request_ends_the_preparation() {
        let c = cfg(&["event=[{at_s = 1.0, set = {\"fault.kind\" = \"inner-extended\"}}]"])
            .unwrap_or_else(|e| panic!("{e}"));
        let stop = crate::stop::Stop::new();
        assert!(matches!(events_or_stop(&c, &stop), Ok(Some(ch)) if ch.len() == 1));
        stop.request();
        assert!(matches!(events_or_stop(&c, &stop), Ok(None)));
    }

    #[test]
    fn only_changeable_keys_in_time_order_with_valid_values() {
        let err = |over: &str| match cfg(&[over]) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("{over} was accepted"),
        };
        let e = err("event=[{at_s = 1.0, set = {\"bearing.balls\" = 9}}]");
        assert!(
            e.contains("bearing.balls") && e.contains("cannot change"),
            "{e}"
        );
        let e = err(
            "event=[{at_s = 2.0, set = {\"fault.kind\" = \"inner-localized\"}}, {at_s = 1.0, set = {\"fault.kind\" = \"none\"}}]",
        );
        assert!(
            e.contains("event[1].at_s") && e.contains("time order"),
            "{e}"
        );
        let e = err("event=[{at_s = 1.0, set = {\"rig.shaft_speed_hz\" = 90.0}}]");
        assert!(
            e.contains("event[0].set") && e.contains("rig.shaft_speed_hz"),
            "{e}"
        );
        let e = err("event=[{at_s = -1.0, set = {\"fault.kind\" = \"none\"}}]");
        assert!(e.contains("event[0].at_s"), "{e}");
        let e = err("event=[{at_s = 1.0, set = {}}]");
        assert!(e.contains("at least one key"), "{e}");
        let e = err("event=[{at_s = 1.0, set = {\"fault.kind\" = \"melted\"}}]");
        assert!(e.contains("event[0].set"), "{e}");
    }

    #[test]
    fn a_running_rig_slows_to_the_lowest_speed() {
        // the warm-up (0.2 s) must hold a revolution of the start's speed, where it measures
        // the noise's reference; a later set point of 1 Hz needs no warm-up of its own
        let c = cfg(&["event=[{at_s = 1.0, set = {\"rig.shaft_speed_hz\" = 1.0}}]"])
            .unwrap_or_else(|e| panic!("{e}"));
        let ch = events(&c).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(ch[0].config.rig.speed_profile_hz.last(), Some(&[5.5, 1.0]));
        // the start itself is still held to it
        let e = match cfg(&["rig.shaft_speed_hz=1.0"]) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("a 1 Hz start with a 0.2 s warm-up was accepted"),
        };
        assert!(e.contains("daq.warmup_s"), "{e}");
    }
}
