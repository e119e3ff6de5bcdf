//! The real-data tier: genuine CWRU bearing records (`../shared/realdata/cwru`, beside the
//! repository; never copied into it), imported and diagnosed end to end with the two
//! commands a user runs. Only the development records are used here. Each test skips, with
//! a message, where the records are absent, so a clone elsewhere still passes.

mod common;

use common::{rigsim, run_ok, temp_dir};
use std::path::PathBuf;

fn records() -> Option<PathBuf> {
    let dir = std::env::var_os("RIGSIM_REALDATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| common::root().join("../shared/realdata"))
        .join("cwru");
    if dir.join("normal_0_97.mat").is_file() {
        Some(dir)
    } else {
        eprintln!(
            "skipped: the CWRU records are not at {} (set RIGSIM_REALDATA to their folder's parent)",
            dir.display()
        );
        None
    }
}

/// `rigsim import` then `rigsim diagnose` of one record; returns summary.json.
fn diagnose_record(file: &str, record: u32, fs_hz: u32, end: &str) -> Option<serde_json::Value> {
    let dir = records()?;
    let tmp = temp_dir(&format!("cwru{record}"));
    let bag = tmp.path().join("rec.mcap");
    let out = tmp.path().join("diag");
    let n = format!("X{record:03}");
    let (machine, channel) = match end {
        "DE" => ("machines/cwru-drive-end.toml", format!("{n}_DE_time")),
        _ => ("machines/cwru-fan-end.toml", format!("{n}_FE_time")),
    };
    run_ok(
        rigsim()
            .arg("import")
            .arg(dir.join(file))
            .arg("--out")
            .arg(&bag)
            .arg("--machine")
            .arg(common::root().join(machine))
            .args(["--channel", &channel, "--speed-from", &format!("{n}RPM")])
            .args(["--sample-rate-hz", &fs_hz.to_string(), "--unit", "g"]),
    );
    run_ok(rigsim().arg("diagnose").arg(&bag).arg("--out").arg(&out));
    let text = std::fs::read_to_string(out.join("summary.json"))
        .unwrap_or_else(|e| panic!("summary.json of {record}: {e}"));
    Some(serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}")))
}

fn verdict(s: &serde_json::Value) -> &str {
    s["verdict"].as_str().unwrap_or("")
}

/// The healthy machine is cyclostationary at its shaft speed (its coherence at alpha =
/// shaft speed is 2.6x the floor) but is good: shaft-rate content alone is no fault.
#[test]
fn the_healthy_record_97_is_good() {
    let Some(s) = diagnose_record("normal_0_97.mat", 97, 48_000, "DE") else {
        return;
    };
    assert_eq!(verdict(&s), "good", "{}", s["reason"]);
    assert!(s["findings"].as_array().is_some_and(|f| f.is_empty()));
    assert_eq!(s["speed"]["source"], "declared");
    // the declared 1796 rpm, and the machine read from the bag's state
    let hz = s["speed"]["mean_hz"].as_f64().unwrap_or(0.0);
    assert!((hz - 1796.0 / 60.0).abs() < 1e-9, "{hz}");
    assert_eq!(s["bearing"], "drive_end");
    // a bench without gears is not passed as having good gears: it has none to check
    assert!(s["indicators"]["pinion"].is_null(), "{}", s["indicators"]);
}

#[test]
fn the_inner_race_records_105_and_109_are_inner_localized() {
    for (file, rec, fs) in [
        ("12k_Drive_End_IR007_0_105.mat", 105, 12_000),
        // 48 kHz: the kurtogram's best band shows BPFI weakly; another band shows it
        ("48k_Drive_End_IR007_0_109.mat", 109, 48_000),
    ] {
        let Some(s) = diagnose_record(file, rec, fs, "DE") else {
            return;
        };
        assert_eq!(verdict(&s), "inner-localized", "{rec}: {}", s["reason"]);
        assert_eq!(s["findings"][0]["component"], "drive_end", "{rec}");
        // no width claimed from a measured record: on these 0.18 mm pits the method read
        // 1.57 and 0.44 mm with intervals that missed the truth
        let f = &s["findings"][0];
        assert!(f["size_m"].is_null(), "{rec}: {f}");
        assert!(
            f["size_reason"]
                .as_str()
                .is_some_and(|r| r.contains("measured recording")),
            "{rec}: {f}"
        );
    }
}

#[test]
fn the_outer_race_records_130_135_and_294_are_outer_localized() {
    for (file, rec, fs, end) in [
        ("12k_Drive_End_OR007@6_0_130.mat", 130, 12_000, "DE"),
        ("48k_Drive_End_OR007@6_0_135.mat", 135, 48_000, "DE"),
        // the fan-end bearing (8 balls), through the fan-end machine
        ("12k_Fan_End_OR007@6_0_294.mat", 294, 12_000, "FE"),
    ] {
        let Some(s) = diagnose_record(file, rec, fs, end) else {
            return;
        };
        assert_eq!(verdict(&s), "outer-localized", "{rec}: {}", s["reason"]);
    }
}

#[test]
fn the_ball_record_223_is_ball_localized() {
    let Some(s) = diagnose_record("12k_Drive_End_B021_1_223.mat", 223, 12_000, "DE") else {
        return;
    };
    assert_eq!(verdict(&s), "ball-localized", "{}", s["reason"]);
}

/// Records the published benchmark grades as not (or barely) diagnosable get an honest
/// answer, never another fault's name.
#[test]
fn undiagnosable_records_118_and_197_get_no_wrong_name() {
    for (file, rec, right) in [
        ("12k_Drive_End_B007_0_118.mat", 118, "ball-localized"),
        ("12k_Drive_End_OR014@6_0_197.mat", 197, "outer-localized"),
    ] {
        let Some(s) = diagnose_record(file, rec, 12_000, "DE") else {
            return;
        };
        let v = verdict(&s);
        assert!(
            ["good", "abnormal", right].contains(&v),
            "{rec}: {v}: {}",
            s["reason"]
        );
        assert!(
            s["confidence"]["level"].is_string(),
            "{rec}: {}",
            s["confidence"]
        );
    }
}

/// The CWRU twins beside their records, on a seed the calibration never ran: the measures
/// of docs/calibration-cwru.md within the tolerances that hold today (rms within 1.5x,
/// kurtosis within 30 %, the fault's envelope line within 3x, the PSD's peak above 1 kHz
/// within 30 %). The measures that do not hold yet are false here; the record says why.
#[test]
fn the_cwru_twins_look_like_their_records() {
    use rigsim::calibration::{cwru_development, measure, twin_signal};
    let Some(dir) = records() else {
        return;
    };
    // (record, rms, kurtosis, line, psd peak): which measures hold
    let holds = [
        (97, true, true, true, true),
        (105, true, true, true, true),
        (109, false, true, true, true),
        (130, false, true, true, true),
        (135, false, true, true, true),
        (197, false, false, false, false),
        (118, true, false, false, true),
        (223, false, false, true, false),
        (294, true, true, true, true),
    ];
    let mut plans = rigsim::dsp::Plans::new();
    for (record, rms, kurt, line, psd) in holds {
        let Some(c) = cwru_development().into_iter().find(|c| c.record == record) else {
            panic!("{record} is no development record");
        };
        let table =
            rigsim::import::formats::read(&dir.join(&c.file), rigsim::import::MAX_INPUT_BYTES)
                .unwrap_or_else(|e| panic!("{e}"));
        let (channel, rpm) = c
            .variables(table.channel_names())
            .unwrap_or_else(|| panic!("{record}: no channel of its own"));
        let c = c.clone().at_rpm(table.scalar(&rpm));
        let real: Vec<f64> = table
            .channel(&channel)
            .unwrap_or_else(|| panic!("{record}: no {channel}"))
            .iter()
            .map(|v| v * rigsim::import::STANDARD_GRAVITY_M_S2)
            .collect();
        let (sim, cfg) = twin_signal(&c, 9404, 10.0, common::root(), &[])
            .unwrap_or_else(|e| panic!("{record}: {e}"));
        let f = c.fault_hz(&rigsim::rig::BearingGeometry::from_config(&cfg.bearing).orders());
        let (r, s) = (
            measure(&mut plans, &real, c.sample_rate_hz, f),
            measure(&mut plans, &sim, c.sample_rate_hz, f),
        );
        let ratio = |a: f64, b: f64| (a / b).max(b / a);
        if rms {
            assert!(
                ratio(s.rms_m_s2, r.rms_m_s2) <= 1.5,
                "{record} rms: {s:?} {r:?}"
            );
        }
        if kurt {
            assert!(
                (s.kurtosis / r.kurtosis - 1.0).abs() <= 0.3,
                "{record} kurtosis: {s:?} {r:?}"
            );
        }
        if let (true, Some(a), Some(b)) = (line, s.line_ratio, r.line_ratio) {
            assert!(ratio(a, b) <= 3.0, "{record} line: {s:?} {r:?}");
        }
        if psd {
            assert!(
                (s.psd_peak_hz / r.psd_peak_hz - 1.0).abs() <= 0.3,
                "{record} psd: {s:?} {r:?}"
            );
        }
    }
}

/// Each twin gets its record's verdict from `rigsim diagnose` (the twins of 118 and 197 are
/// left out: their records get none). The twin is simulated as a user would, with the
/// configuration file and the condition's `--set` overrides, on a seed the calibration
/// never ran; it needs no record.
#[test]
fn the_cwru_twins_get_their_records_verdicts() {
    use rigsim::calibration::cwru_development;
    for (record, want) in [
        (97, "good"),
        (105, "inner-localized"),
        (109, "inner-localized"),
        (130, "outer-localized"),
        (135, "outer-localized"),
        (223, "ball-localized"),
        (294, "outer-localized"),
    ] {
        let Some(c) = cwru_development().into_iter().find(|c| c.record == record) else {
            panic!("{record} is no development record");
        };
        let tmp = temp_dir(&format!("twin{record}"));
        let bag = tmp.path().join("twin.mcap");
        let out = tmp.path().join("diag");
        let mut sim = rigsim();
        sim.arg("simulate")
            .arg("--config")
            .arg(common::root().join(c.config_file()))
            .args(["--seconds", "5", "--out"])
            .arg(&bag);
        for set in c.overrides(9404) {
            sim.args(["--set", &set]);
        }
        run_ok(&mut sim);
        run_ok(rigsim().arg("diagnose").arg(&bag).arg("--out").arg(&out));
        let text = std::fs::read_to_string(out.join("summary.json"))
            .unwrap_or_else(|e| panic!("summary.json of twin {record}: {e}"));
        let s: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(verdict(&s), want, "twin {record}: {}", s["reason"]);
    }
}
