//! The rig's changeable keys as ROS 2 parameters of the simulator node, with the config's
//! names (`ros2 param set /rig/rigsim_sim fault.kind inner-extended`). A set is checked
//! exactly as a timeline event is ([`RigConfig::with_changes`]): a value that breaks a rule
//! is refused with `successful: false` and the rule as the reason, and nothing changes. An
//! accepted one goes to the model's thread, which schedules it at the next block the model
//! has not reached ([`crate::daq::Daq::schedule_live`]).

use crate::config::{CHANGEABLE_KEYS, RigConfig};
use ros2_client::{NodeOptions, ParameterValue};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};

/// A set accepted by the node: (key, TOML value).
pub type LiveSet = Vec<(String, toml::Value)>;

/// The value of a dotted key in a configuration, as a parameter. A key the serialized
/// config leaves out holds its default (fields added later are skipped while they do, so
/// older configs record as before): its value is the embedded defaults'.
fn current(cfg: &RigConfig, key: &str) -> Option<ParameterValue> {
    let lookup = |mut v: toml::Value| -> Option<toml::Value> {
        for part in key.split('.') {
            v = v.get(part)?.clone();
        }
        Some(v)
    };
    let v = lookup(toml::Value::try_from(cfg).ok()?).or_else(|| {
        lookup(toml::Value::Table(
            crate::config::DEFAULT_TOML.parse::<toml::Table>().ok()?,
        ))
    })?;
    match v {
        toml::Value::Float(x) => Some(ParameterValue::Double(x)),
        toml::Value::Integer(i) => Some(ParameterValue::Integer(i)),
        toml::Value::String(s) => Some(ParameterValue::String(s)),
        toml::Value::Boolean(b) => Some(ParameterValue::Boolean(b)),
        _ => None,
    }
}

fn to_toml(value: &ParameterValue) -> Result<toml::Value, String> {
    match value {
        ParameterValue::Double(x) => Ok(toml::Value::Float(*x)),
        ParameterValue::Integer(i) => Ok(toml::Value::Integer(*i)),
        ParameterValue::String(s) => Ok(toml::Value::String(s.clone())),
        ParameterValue::Boolean(b) => Ok(toml::Value::Boolean(*b)),
        other => Err(format!(
            "{:?} values are not used by the rig (numbers and strings are)",
            other.to_parameter_type()
        )),
    }
}

/// The longest string value a parameter takes, bytes: the rig's keys take numbers and short
/// names.
pub const MAX_VALUE_BYTES: usize = 1024;

/// The longest reason a refusal carries, bytes. A reason quotes the value, so a 70 KB value
/// made a 70 KB reply, over one datagram and so sent as DATA_FRAG fragments. Those reached
/// no client until the vendored RustDDS stopped writing a stray byte before a fragment's
/// inline QoS (the reply's related sample identity): Fast DDS and Cyclone DDS dropped every
/// fragment as malformed, and the reliable reply stream stalled behind it
/// (docs/upstream/rustdds-datafrag-inline-qos.md). Large replies arrive now; a refusal still
/// need not echo 70 KB back.
pub const MAX_REASON_BYTES: usize = 2048;

/// `reason`, cut to [`MAX_REASON_BYTES`] on a character boundary, saying so.
fn bounded(reason: String) -> String {
    if reason.len() <= MAX_REASON_BYTES {
        return reason;
    }
    let mut end = MAX_REASON_BYTES - 64;
    while !reason.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}... ({} bytes in all)", &reason[..end], reason.len())
}

/// The configuration in force after `key = value`, or the rule it breaks (a reason of at
/// most [`MAX_REASON_BYTES`]).
fn check(
    shared: &Mutex<RigConfig>,
    key: &str,
    value: &ParameterValue,
) -> Result<RigConfig, String> {
    check_unbounded(shared, key, value).map_err(bounded)
}

fn check_unbounded(
    shared: &Mutex<RigConfig>,
    key: &str,
    value: &ParameterValue,
) -> Result<RigConfig, String> {
    if let ParameterValue::String(s) = value
        && s.len() > MAX_VALUE_BYTES
    {
        return Err(format!(
            "{key}: a value of {} bytes: a parameter's value is at most {MAX_VALUE_BYTES} \
             bytes (the rig's keys take numbers and short names)",
            s.len()
        ));
    }
    let key = bounded(key.to_string());
    let key = key.as_str();
    let v = to_toml(value).map_err(|e| format!("{key}: {e}"))?;
    let cfg = shared
        .lock()
        .map_err(|_| "the rig's parameter state is unavailable".to_string())?;
    let changed = cfg
        .with_changes(&[(key.to_string(), v)], "parameter")
        .map_err(|e| e.to_string())?;
    // the physical rules a run checks before it starts (the bench's contacts)
    crate::daq::check_config(&changed).map_err(|e| format!("parameter {key}: {e}"))?;
    Ok(changed)
}

/// The configuration the parameters stand for, shared by the node's set requests and the
/// loop that publishes the rig: the start's, each accepted set, and each change as it takes
/// effect ([`follow`]).
pub type Shared = Arc<Mutex<RigConfig>>;

/// `options` with every changeable key declared at its value in `shared`, a validator that
/// applies the config's rules and a set action that sends each accepted change to `tx`.
pub fn declare(options: NodeOptions, shared: &Shared, tx: Sender<LiveSet>) -> NodeOptions {
    let shared = shared.clone();
    let cfg = match shared.lock() {
        Ok(c) => c.clone(),
        Err(p) => p.into_inner().clone(),
    };
    let cfg = &cfg;
    let mut options = options;
    for key in CHANGEABLE_KEYS {
        if let Some(v) = current(cfg, key) {
            options = options.declare_parameter(key, v);
        }
    }
    let for_check = shared.clone();
    let tx = Mutex::new(tx);
    options
        .parameter_validator(Box::new(move |key, value| {
            check(&for_check, key, value).map(|_| ())
        }))
        .parameter_set_action(Box::new(move |key, value| {
            let next = check(&shared, key, value)?;
            let mut now = shared
                .lock()
                .map_err(|_| "the rig's parameter state is unavailable".to_string())?;
            // declaring the parameters runs this with the values already in force
            if current(&now, key).as_ref() == Some(value) {
                return Ok(());
            }
            *now = next;
            let v = to_toml(value)?;
            tx.lock()
                .map_err(|_| "the rig's parameter state is unavailable".to_string())?
                .send(vec![(key.to_string(), v)])
                .map_err(|_| "the rig has stopped".to_string())
        }))
}

/// A change took effect: the parameters stand for its configuration from now on, so a
/// later set is checked against it, and the keys a timeline event set take their new
/// values on the node (`ros2 param get` shows them; /parameter_events announces them). A
/// live set's key is already the node's; and only the event's own keys are set, so a live
/// set accepted but not yet in force (the model runs a few blocks ahead) keeps its value.
pub fn follow(node: &ros2_client::Node, shared: &Shared, change: &crate::timeline::Change) {
    if let Ok(mut now) = shared.lock() {
        *now = change.config.clone();
    }
    if !matches!(change.cause, crate::timeline::Cause::Event(_)) {
        return;
    }
    for (key, _) in &change.set {
        let Some(is) = current(&change.config, key) else {
            continue;
        };
        if node.get_parameter(key).as_ref() != Some(&is) {
            // the set action finds the value in force and sends nothing back to the rig
            if let Err(e) = node.set_parameter(key, is) {
                eprintln!("rigsim sim: WARNING: parameter {key} not updated to the rig's: {e}");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_and_rules_are_the_configs() {
        let cfg = RigConfig::default();
        assert_eq!(
            current(&cfg, "fault.kind"),
            Some(ParameterValue::String("none".into()))
        );
        assert_eq!(
            current(&cfg, "rig.shaft_speed_hz"),
            Some(ParameterValue::Double(10.0))
        );
        assert_eq!(
            current(&cfg, "fault.bearing"),
            Some(ParameterValue::Integer(1))
        );
        // a field left out of the serialized config while it holds its default
        assert_eq!(
            current(&cfg, "fault.roughness_step_fraction"),
            Some(ParameterValue::Double(0.0))
        );
        let mut stepped = cfg.clone();
        stepped.fault.roughness_step_fraction = 0.25;
        assert_eq!(
            current(&stepped, "fault.roughness_step_fraction"),
            Some(ParameterValue::Double(0.25))
        );
        // every changeable key is a parameter
        for key in CHANGEABLE_KEYS {
            assert!(current(&cfg, key).is_some(), "{key}");
        }
        let shared = Mutex::new(cfg);
        let ok = check(
            &shared,
            "fault.kind",
            &ParameterValue::String("inner-extended".into()),
        );
        assert!(ok.is_ok_and(|c| c.fault.kind.as_str() == "inner-extended"));
        let e = check(
            &shared,
            "fault.kind",
            &ParameterValue::String("melted".into()),
        )
        .err()
        .unwrap_or_default();
        assert!(e.contains("fault.kind") || e.contains("melted"), "{e}");
        let e = check(&shared, "rig.shaft_speed_hz", &ParameterValue::Double(90.0))
            .err()
            .unwrap_or_default();
        assert!(e.contains("between 1 and 60"), "{e}");
        let e = check(&shared, "fault.bearing", &ParameterValue::Integer(9))
            .err()
            .unwrap_or_default();
        assert!(e.contains("fault.bearing"), "{e}");
        let e = check(&shared, "fault.kind", &ParameterValue::BooleanArray(vec![]))
            .err()
            .unwrap_or_default();
        assert!(e.contains("not used"), "{e}");
        // an oversized value is refused by its size, and no reason outgrows a datagram
        let e = check(
            &shared,
            "fault.kind",
            &ParameterValue::String("y".repeat(70_000)),
        )
        .err()
        .unwrap_or_default();
        assert!(
            e.contains("70000 bytes") && e.contains("at most 1024"),
            "{e}"
        );
        let e = check(
            &shared,
            "fault.kind",
            &ParameterValue::String("é".repeat(500)),
        )
        .err()
        .unwrap_or_default();
        assert!(
            e.len() <= MAX_REASON_BYTES && e.contains("unknown fault kind"),
            "{e}"
        );
        let long_key = "é".repeat(50_000);
        let e = check(&shared, &long_key, &ParameterValue::Double(1.0))
            .err()
            .unwrap_or_default();
        assert!(
            e.len() <= MAX_REASON_BYTES && e.contains("bytes in all"),
            "{e}"
        );
    }

    /// A live change meets the bench's physical rules as a start does: a round pit wider
    /// than its contact is refused by its key, a narrower one taken.
    #[test]
    fn a_live_change_meets_the_benchs_contact_rules() {
        let file =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/cwru-drive-end.toml");
        let sets = vec!["fault.kind=\"outer-localized\"".to_string()];
        let cfg = RigConfig::from_file(&file, &sets).unwrap_or_else(|e| panic!("{e}"));
        let shared = Arc::new(Mutex::new(cfg));
        let e = check(
            &shared,
            "fault.spall_width_m",
            &ParameterValue::Double(5e-3),
        )
        .err()
        .unwrap_or_default();
        assert!(
            e.contains("fault.spall_width_m") && e.contains("round pit"),
            "{e}"
        );
        assert!(
            check(
                &shared,
                "fault.spall_width_m",
                &ParameterValue::Double(0.5e-3)
            )
            .is_ok()
        );
    }
}
