//! A dataset spec and the plan it expands to, pure: TOML text in, the list of items out.
//!
//! ```
//! use rigsim::dataset::spec::Plan;
//! let plan = Plan::from_toml("spec.toml", r#"
//!     seconds = 1.0
//!     [grid]
//!     "fault.kind" = ["none", "outer-localized"]
//!     seed = [1, 2]
//! "#, None).expect("a valid spec");
//! assert_eq!(plan.items.len(), 4);
//! assert_eq!(plan.axes, ["fault.kind", "seed"]);
//! ```

use super::DatasetError;
use crate::config::RigConfig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use toml::Value;

/// The largest plan (items) a spec may expand to; a typo in a grid should not plan a
/// billion recordings.
pub const MAX_ITEMS: usize = 1_000_000;

/// The key of an axis that sets the item's simulated seconds rather than a config field.
pub const SECONDS_KEY: &str = "seconds";

/// The spec file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecFile {
    /// simulated seconds per item (an axis `seconds` overrides it)
    #[serde(default = "one_second")]
    seconds: f64,
    /// the spec's own seed: draws of the random design
    #[serde(default)]
    seed: u64,
    /// a base configuration file, relative to the spec's folder
    config: Option<String>,
    /// stamp of every item's first sample, ns since the Unix epoch (fixed, so the same spec
    /// gives the same bytes)
    #[serde(default)]
    start_time_ns: u64,
    /// topic namespace of the bags
    #[serde(default = "rig_namespace")]
    namespace: String,
    #[serde(default)]
    base: toml::Table,
    #[serde(default)]
    grid: toml::Table,
    #[serde(default)]
    random: toml::Table,
}

fn one_second() -> f64 {
    1.0
}

fn rig_namespace() -> String {
    "/rig".into()
}

/// A distribution of the random design.
#[derive(Debug, Clone, PartialEq)]
pub enum Draw {
    /// uniform in [lo, hi]
    Uniform(f64, f64),
    /// log-uniform in [lo, hi], both > 0 (sizes, speeds: equal weight per octave)
    LogUniform(f64, f64),
    /// an integer in [lo, hi], each equally likely
    Integer(i64, i64),
    /// one of the values, each equally likely
    Choice(Vec<Value>),
}

const DRAWS: &str = "`{ uniform = [lo, hi] }`, `{ log_uniform = [lo, hi] }`, \
                     `{ integer = [lo, hi] }` or `{ choice = [a, b, ...] }`";

impl Draw {
    fn parse(key: &str, t: &toml::Table) -> Result<Self, DatasetError> {
        let bad = |why: String| DatasetError::Spec {
            key: format!("random.\"{key}\""),
            message: why,
        };
        if t.len() != 1 {
            return Err(bad(format!("must be exactly one of {DRAWS}")));
        }
        let (kind, v) = t
            .iter()
            .next()
            .ok_or_else(|| bad(format!("one of {DRAWS}")))?;
        let pair = |v: &Value| -> Result<(f64, f64), DatasetError> {
            let a = v.as_array().filter(|a| a.len() == 2);
            let num = |x: &Value| x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
            match a.map(|a| (num(&a[0]), num(&a[1]))) {
                Some((Some(lo), Some(hi))) if lo.is_finite() && hi.is_finite() && lo <= hi => {
                    Ok((lo, hi))
                }
                _ => Err(bad(format!(
                    "`{kind}` needs [lo, hi]: two finite numbers with lo <= hi"
                ))),
            }
        };
        match kind.as_str() {
            "uniform" => pair(v).map(|(lo, hi)| Draw::Uniform(lo, hi)),
            "log_uniform" => {
                let (lo, hi) = pair(v)?;
                if lo <= 0.0 {
                    return Err(bad("`log_uniform` needs lo > 0".into()));
                }
                Ok(Draw::LogUniform(lo, hi))
            }
            "integer" => {
                let a = v.as_array().filter(|a| a.len() == 2);
                match a.map(|a| (a[0].as_integer(), a[1].as_integer())) {
                    Some((Some(lo), Some(hi))) if lo <= hi => Ok(Draw::Integer(lo, hi)),
                    _ => Err(bad(
                        "`integer` needs [lo, hi]: two integers, lo <= hi".into()
                    )),
                }
            }
            "choice" => match v.as_array() {
                Some(a) if !a.is_empty() => Ok(Draw::Choice(a.clone())),
                _ => Err(bad("`choice` needs a non-empty list".into())),
            },
            other => Err(bad(format!("`{other}` is not a distribution: use {DRAWS}"))),
        }
    }

    fn sample(&self, rng: &mut ChaCha8Rng) -> Value {
        match self {
            Draw::Uniform(lo, hi) => Value::Float(lo + (hi - lo) * rng.random::<f64>()),
            Draw::LogUniform(lo, hi) => {
                Value::Float((lo.ln() + (hi.ln() - lo.ln()) * rng.random::<f64>()).exp())
            }
            Draw::Integer(lo, hi) => Value::Integer(rng.random_range(*lo..=*hi)),
            Draw::Choice(v) => v[rng.random_range(0..v.len())].clone(),
        }
    }
}

/// One recording of the dataset.
#[derive(Debug, Clone)]
pub struct Item {
    /// position in the plan (shards and the manifest's row order follow it)
    pub index: usize,
    /// stable name: a hash of everything that makes the recording's bytes
    pub id: String,
    /// the swept values, in the order of [`Plan::axes`]
    pub values: Vec<Value>,
    pub seconds: f64,
    /// sha256 of the item's configuration as TOML (the text its `RigState` carries)
    pub config_sha256: String,
    /// what the manifest's label columns say of it
    pub labels: Labels,
}

/// An item's labels, taken from its configuration when the plan is made. The plan keeps
/// these, not the configurations (a million of those took 1.5 GB):
/// [`Plan::config`] builds an item's configuration again when it is written.
#[derive(Debug, Clone)]
pub struct Labels {
    /// the fault the recording really holds
    pub truth: crate::stream::GroundTruth,
    /// the sensors' names, space-separated
    pub sensors: String,
    /// the item's timeline: `sample:key=value` per change, changes separated by `; `
    pub changes: String,
}

impl Labels {
    fn of(cfg: &RigConfig, seconds: f64) -> Labels {
        let sensors: Vec<String> = cfg.sensors().into_iter().map(|s| s.name).collect();
        Labels {
            truth: crate::stream::recording_truth(cfg, seconds),
            sensors: sensors.join(" "),
            changes: changes(cfg),
        }
    }
}

/// The configuration's timeline as one cell (empty without events; the labels hold from
/// sample 0 to the first change).
pub(crate) fn changes(cfg: &RigConfig) -> String {
    crate::timeline::events(cfg)
        .map(|ch| {
            ch.iter()
                .map(|c| {
                    let set: Vec<String> = c
                        .set
                        .iter()
                        .map(|(k, v)| format!("{k}={}", cell(v)))
                        .collect();
                    format!("{}:{}", c.sample_index, set.join(" "))
                })
                .collect::<Vec<_>>()
                .join("; ")
        })
        .unwrap_or_default()
}

/// The items of a spec, checked.
#[derive(Debug, Clone)]
pub struct Plan {
    /// the swept keys: the grid's (sorted), then the random design's (sorted)
    pub axes: Vec<String>,
    pub items: Vec<Item>,
    pub start_time_ns: u64,
    pub namespace: String,
    /// what an item's configuration is built from: the spec's origin, its `[base]` layers
    /// and the base configuration file (origin and text)
    origin: String,
    base: Vec<(String, Value, String)>,
    base_config: Option<(String, String)>,
}

use crate::config::flatten_keys as flatten;

fn is_distribution(t: &toml::Table) -> bool {
    t.len() == 1
        && t.keys()
            .all(|k| matches!(k.as_str(), "uniform" | "log_uniform" | "integer" | "choice"))
}

/// A value as one CSV/plan cell: strings bare, everything else as inline TOML.
pub fn cell(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

impl Plan {
    /// Expands a spec. `origin` names it in errors; `base_config` is the text of the file
    /// the spec's `config` key names, read by the caller (`None`: the spec names none).
    pub fn from_toml(
        origin: &str,
        text: &str,
        base_config: Option<(&str, &str)>,
    ) -> Result<Plan, DatasetError> {
        let spec = read_spec(origin, text, base_config)?;
        let base: Vec<(String, Value, String)> = spec
            .base
            .iter()
            .map(|(k, v)| (k.clone(), v.clone(), format!("{origin} [base] `{k}`")))
            .collect();
        let grid = grid_axes(&spec.grid)?;
        let (count, draws) = random_design(&spec.random)?;
        let axes = swept_axes(&grid, &draws)?;
        let points = item_count(&grid, count)?;

        let mut items = Vec::with_capacity(points);
        let mut errors = Vec::new();
        let mut failed = Failures::default();
        let mut seen: BTreeMap<String, usize> = BTreeMap::new();
        // a large plan takes a while: a stop request (SIGINT / SIGTERM) ends it
        let stop = crate::stop::Stop::process();
        for index in 0..points {
            if index.is_multiple_of(256) && stop.is_requested() {
                return Err(DatasetError::Interrupted {
                    done: index,
                    total: points,
                });
            }
            let values = point_values(index, count, &grid, &draws, spec.seed);
            match build_item(origin, index, &axes, values, &spec, &base, base_config) {
                Ok(item) => {
                    if let Some(&first) = seen.get(&item.id) {
                        errors.push(format!(
                            "items {first} and {index} are the same recording (id {}): \
                             make the axes differ, e.g. by seed",
                            item.id
                        ));
                    }
                    seen.insert(item.id.clone(), index);
                    items.push(item);
                }
                Err((what, message)) => failed.add(index, what, message),
            }
            if errors.len() >= 10 || failed.by_message.len() >= 10 || failed.count >= 1000 {
                break;
            }
        }
        errors.extend(failed.messages(points));
        if !errors.is_empty() {
            return Err(DatasetError::Items(errors));
        }
        Ok(Plan {
            axes,
            items,
            start_time_ns: spec.start_time_ns,
            namespace: spec.namespace,
            origin: origin.to_string(),
            base,
            base_config: base_config.map(|(o, t)| (o.to_string(), t.to_string())),
        })
    }

    /// The configuration of `item`, built from the same layers as when it was planned.
    pub fn config(&self, item: &Item) -> Result<RigConfig, DatasetError> {
        let (layers, _) = item_layers(&self.origin, &self.axes, &item.values, &self.base);
        let base_config = self
            .base_config
            .as_ref()
            .map(|(o, t)| (o.as_str(), t.as_str()));
        RigConfig::from_keyed(base_config, &layers).map_err(|e| DatasetError::Item {
            id: item.id.clone(),
            message: e.to_string(),
        })
    }

    /// What makes a dataset folder this dataset: the axes, the items and the output format.
    pub fn fingerprint(&self, format: &str) -> String {
        let mut h = Sha256::new();
        h.update(format.as_bytes());
        for a in &self.axes {
            h.update(b"\naxis ");
            h.update(a.as_bytes());
        }
        for it in &self.items {
            h.update(b"\n");
            h.update(it.id.as_bytes());
        }
        hex(&h.finalize())
    }
}

/// `key=value, ...` of an item's swept values.
pub(crate) fn describe(axes: &[String], values: &[Value]) -> String {
    axes.iter()
        .zip(values)
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Parses the spec and checks what does not depend on the items: that the caller read
/// the base configuration it names, and the namespace.
fn read_spec(
    origin: &str,
    text: &str,
    base_config: Option<(&str, &str)>,
) -> Result<SpecFile, DatasetError> {
    let spec: SpecFile = toml::from_str(text).map_err(|e| DatasetError::Spec {
        key: origin.to_string(),
        message: e.to_string().trim_end().to_string(),
    })?;
    if spec.config.is_some() != base_config.is_some() {
        return Err(DatasetError::Spec {
            key: "config".into(),
            message: "the base configuration file was not read".into(),
        });
    }
    crate::stream::check_namespace(&spec.namespace).map_err(|e| DatasetError::Spec {
        key: "namespace".into(),
        message: e.to_string(),
    })?;
    Ok(spec)
}

/// The grid's axes by dotted key, each a non-empty list of values.
fn grid_axes(grid: &toml::Table) -> Result<Vec<(String, Value)>, DatasetError> {
    let grid = flatten("", grid, &|_| false);
    for (k, v) in &grid {
        match v.as_array() {
            Some(a) if !a.is_empty() => {}
            _ => {
                return Err(DatasetError::Spec {
                    key: format!("grid.\"{k}\""),
                    message: "a grid axis is a non-empty list of values".into(),
                });
            }
        }
    }
    Ok(grid)
}

/// The random design: the draws per grid point (1 without a design) and each axis's
/// distribution.
fn random_design(random: &toml::Table) -> Result<(usize, Vec<(String, Draw)>), DatasetError> {
    let mut count = None;
    let mut draws = Vec::new();
    for (k, v) in flatten("", random, &is_distribution) {
        if k == "count" {
            count = Some(
                v.as_integer()
                    .filter(|&c| c > 0)
                    .ok_or_else(|| DatasetError::Spec {
                        key: "random.count".into(),
                        message: format!("{v}: the number of draws, an integer >= 1"),
                    })? as usize,
            );
            continue;
        }
        let t = v.as_table().ok_or_else(|| DatasetError::Spec {
            key: format!("random.\"{k}\""),
            message: format!("must be one of {DRAWS}"),
        })?;
        let d = Draw::parse(&k, t)?;
        draws.push((k, d));
    }
    let count = match (count, draws.is_empty()) {
        (None, false) => {
            return Err(DatasetError::Spec {
                key: "random.count".into(),
                message: "a random design needs `count`, the number of draws".into(),
            });
        }
        (c, _) => c.unwrap_or(1),
    };
    Ok((count, draws))
}

/// The swept keys, the grid's then the draws', none in both.
fn swept_axes(
    grid: &[(String, Value)],
    draws: &[(String, Draw)],
) -> Result<Vec<String>, DatasetError> {
    let mut axes: Vec<String> = grid.iter().map(|(k, _)| k.clone()).collect();
    for (k, _) in draws {
        if axes.contains(k) {
            return Err(DatasetError::Spec {
                key: k.clone(),
                message: "is both a grid axis and a random one".into(),
            });
        }
        axes.push(k.clone());
    }
    Ok(axes)
}

/// Grid points times draws, at most [`MAX_ITEMS`].
fn item_count(grid: &[(String, Value)], count: usize) -> Result<usize, DatasetError> {
    grid.iter()
        .map(|(_, v)| v.as_array().map_or(1, Vec::len))
        .try_fold(1usize, |acc, n| acc.checked_mul(n))
        .and_then(|p| p.checked_mul(count))
        .filter(|&n| n <= MAX_ITEMS)
        .ok_or_else(|| DatasetError::Spec {
            key: "grid".into(),
            message: format!("the spec expands to more than {MAX_ITEMS} items"),
        })
}

/// Item `index`'s swept values: the grid's last axis varies fastest, then the draws of
/// one grid point, each item's draws from its own stream of the spec's seed.
fn point_values(
    index: usize,
    count: usize,
    grid: &[(String, Value)],
    draws: &[(String, Draw)],
    seed: u64,
) -> Vec<Value> {
    let mut rest = index / count;
    let mut values = vec![Value::Boolean(false); grid.len()];
    for (slot, (_, v)) in values.iter_mut().zip(grid).rev() {
        let a = v.as_array().map(Vec::as_slice).unwrap_or(&[]);
        *slot = a[rest % a.len()].clone();
        rest /= a.len();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    values.extend(draws.iter().map(|(_, d)| d.sample(&mut rng)));
    values
}

/// Items that could not be built, by message: one message for many items is said once.
#[derive(Default)]
struct Failures {
    by_message: Vec<(String, Vec<(usize, String)>)>,
    count: usize,
}

impl Failures {
    fn add(&mut self, index: usize, what: String, message: String) {
        self.count += 1;
        match self.by_message.iter_mut().find(|(m, _)| *m == message) {
            Some((_, at)) => at.push((index, what)),
            None => self.by_message.push((message, vec![(index, what)])),
        }
    }

    /// One line per message, naming the first few items it is of (of `points` planned).
    fn messages(&self, points: usize) -> Vec<String> {
        let mut errors = Vec::new();
        for (message, at) in &self.by_message {
            let named: Vec<String> = at
                .iter()
                .take(3)
                .map(|(i, what)| match what.is_empty() {
                    true => i.to_string(),
                    false => format!("{i} ({what})"),
                })
                .collect();
            let more = match at.len() {
                n if n > 3 => format!(" and {} more", n - 3),
                _ => String::new(),
            };
            let which = if at.len() == points && points > 1 {
                format!("every item ({points})")
            } else if at.len() == 1 {
                format!("item {}", named[0])
            } else {
                format!("items {}{more}", named.join(", "))
            };
            errors.push(format!("{which}: {message}"));
        }
        errors
    }
}

fn build_item(
    origin: &str,
    index: usize,
    axes: &[String],
    values: Vec<Value>,
    spec: &SpecFile,
    base: &[(String, Value, String)],
    base_config: Option<(&str, &str)>,
) -> Result<Item, (String, String)> {
    let what = describe(axes, &values);
    let (layers, seconds) = item_layers(origin, axes, &values, base);
    let seconds = seconds.unwrap_or(spec.seconds);
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 86_400.0) {
        return Err((
            what,
            format!("seconds = {seconds}: must be a number in (0, 86400]"),
        ));
    }
    let cfg =
        RigConfig::from_keyed(base_config, &layers).map_err(|e| (what.clone(), e.to_string()))?;
    crate::daq::check_run(&cfg).map_err(|e| (what.clone(), e.to_string()))?;
    let toml_text = cfg.to_toml();
    let config_sha256 = sha256_hex(toml_text.as_bytes());
    let id = sha256_hex(
        format!(
            "{toml_text}\nseconds={seconds}\nstart_time_ns={}\nnamespace={}",
            spec.start_time_ns, spec.namespace
        )
        .as_bytes(),
    )[..16]
        .to_string();
    Ok(Item {
        index,
        id,
        values,
        seconds,
        config_sha256,
        labels: Labels::of(&cfg, seconds),
    })
}

/// An item's configuration layers (the `[base]` ones, then one per swept key) and the
/// seconds its `seconds` axis sets, if it has one.
fn item_layers(
    origin: &str,
    axes: &[String],
    values: &[Value],
    base: &[(String, Value, String)],
) -> (Vec<(String, Value, String)>, Option<f64>) {
    let mut layers = base.to_vec();
    let mut seconds = None;
    for (k, v) in axes.iter().zip(values) {
        if k == SECONDS_KEY {
            seconds = Some(
                v.as_float()
                    .or_else(|| v.as_integer().map(|i| i as f64))
                    .unwrap_or(f64::NAN),
            );
        } else {
            layers.push((k.clone(), v.clone(), format!("{origin} `{k}` = {v}")));
        }
    }
    (layers, seconds)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(text: &str) -> Result<Plan, DatasetError> {
        Plan::from_toml("spec", text, None)
    }

    #[test]
    fn the_grid_is_the_cartesian_product_last_axis_fastest() {
        let p = plan(
            r#"
            [grid]
            "fault.kind" = ["none", "inner-localized", "outer-localized", "inner-extended"]
            seed = [1, 2]
            "#,
        )
        .expect("valid");
        assert_eq!(p.items.len(), 8);
        let cells: Vec<String> = p
            .items
            .iter()
            .map(|i| describe(&p.axes, &i.values))
            .collect();
        assert_eq!(cells[0], r#"fault.kind="none", seed=1"#);
        assert_eq!(cells[1], r#"fault.kind="none", seed=2"#);
        assert_eq!(cells[7], r#"fault.kind="inner-extended", seed=2"#);
        let c7 = p.config(&p.items[7]).expect("builds again");
        assert_eq!(c7.seed, 2);
        assert_eq!(c7.fault.kind.as_str(), "inner-extended");
        assert_eq!(p.items[7].labels.truth.fault_kind, "inner-extended");
        // ids differ and do not depend on the position in the plan
        let again = plan(
            r#"
            [grid]
            seed = [2]
            "fault.kind" = ["inner-extended"]
            "#,
        )
        .expect("valid");
        assert_eq!(again.items[0].id, p.items[7].id);
    }

    #[test]
    fn nested_and_quoted_keys_are_the_same_axis() {
        let a = plan("[grid]\nfault.kind = [\"none\"]\n[base]\ndaq.snr_db = 12.0").expect("ok");
        let b =
            plan("[grid]\n\"fault.kind\" = [\"none\"]\n[base]\n\"daq.snr_db\" = 12.0").expect("ok");
        assert_eq!(a.axes, b.axes);
        assert_eq!(a.items[0].id, b.items[0].id);
        assert_eq!(a.config(&a.items[0]).expect("builds").daq.snr_db, 12.0);
    }

    #[test]
    fn random_draws_are_reproducible_and_in_range() {
        let text = r#"
            seed = 7
            [grid]
            "fault.kind" = ["outer-localized", "inner-localized"]
            [random]
            count = 5
            "fault.spall_width_m" = { log_uniform = [0.5e-3, 2e-3] }
            "seed" = { integer = [0, 1000] }
            "#;
        let a = plan(text).expect("valid");
        let b = plan(text).expect("valid");
        assert_eq!(a.items.len(), 10);
        for (x, y) in a.items.iter().zip(&b.items) {
            assert_eq!(x.id, y.id);
            let cfg = a.config(x).expect("builds again");
            let w = cfg.fault.spall_width_m;
            assert!((0.5e-3..=2e-3).contains(&w), "{w}");
            assert!(cfg.seed <= 1000);
            // the labels are the rebuilt configuration's
            assert_eq!(x.labels.truth.fault_size_m, w);
        }
        // draws differ between items, and another spec seed gives other draws
        let widths: std::collections::BTreeSet<u64> = a
            .items
            .iter()
            .map(|i| i.labels.truth.fault_size_m.to_bits())
            .collect();
        assert_eq!(widths.len(), 10);
        let c = plan(&text.replace("seed = 7", "seed = 8")).expect("valid");
        assert_ne!(a.items[0].id, c.items[0].id);
    }

    #[test]
    fn bad_specs_name_what_is_wrong() {
        let cases = [
            ("[grid]\n\"fault.kind\" = []", "non-empty list"),
            ("[grid]\n\"fault.kind\" = \"none\"", "non-empty list"),
            ("[random]\n\"seed\" = { integer = [0, 9] }", "needs `count`"),
            (
                "[random]\ncount = 2\n\"seed\" = { normal = [0, 9] }",
                "must be one of",
            ),
            (
                "[random]\ncount = 2\n\"x\" = { log_uniform = [0, 9] }",
                "lo > 0",
            ),
            ("[random]\ncount = 0", "integer >= 1"),
            ("speed = 3", "unknown field"),
            (
                "[grid]\n\"fault.kind\" = [\"inner\"]",
                "item 0 (fault.kind=\"inner\")",
            ),
            (
                "[grid]\n\"bearing.clearance_m\" = [-1.0]",
                "bearing.clearance_m",
            ),
            (
                "[grid]\nseconds = [1, -2]",
                "item 1 (seconds=-2): seconds = -2",
            ),
            (
                "[grid]\n\"daq.snr_db\" = [12.0, 12.0]",
                "items 0 and 1 are the same",
            ),
            (
                "[grid]\na = [1,2,3,4,5,6,7,8,9,10]\nb = [1,2,3,4,5,6,7,8,9,10]\nc = [1,2,3,4,5,6,7,8,9,10]\nd = [1,2,3,4,5,6,7,8,9,10]\ne = [1,2,3,4,5,6,7,8,9,10]\nf = [1,2,3,4,5,6,7,8,9,10]\ng = [1,2]",
                "more than",
            ),
            ("namespace = \"rig\"", "namespace"),
            // the model's own checks run in the plan too
            (
                "[grid]\n\"bearing.hertz_constant_n_per_m1_5\" = [1e14]",
                "raise daq.substeps",
            ),
        ];
        for (text, want) in cases {
            let e = plan(text).expect_err(text).to_string();
            assert!(e.contains(want), "{text}: {e}");
        }
    }

    #[test]
    fn the_fingerprint_follows_items_and_format() {
        let a = plan("[grid]\nseed = [1, 2]").expect("ok");
        let b = plan("[grid]\nseed = [1, 3]").expect("ok");
        assert_eq!(a.fingerprint("mcap"), a.fingerprint("mcap"));
        assert_ne!(a.fingerprint("mcap"), a.fingerprint("npy"));
        assert_ne!(a.fingerprint("mcap"), b.fingerprint("mcap"));
    }
}
