//! The cost of a long `[[event]]` timeline: preparing n speed events (what `simulate`,
//! `config --check` and the dataset labels do before the first sample), for n = 1500, 3000
//! and 6000, with the profile points the changes hold. Linear growth doubles both with n;
//! the whole history in every change (the earlier design) quadrupled them.
//!
//! Run: `cargo bench --bench timeline`

use rigsim::config::RigConfig;
use std::time::Instant;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn timeline(n: usize) -> Result<RigConfig, rigsim::config::ConfigError> {
    let list: Vec<String> = (0..n)
        .map(|k| {
            format!(
                "{{at_s = {}, set = {{\"rig.shaft_speed_hz\" = {}}}}}",
                0.01 * (k + 1) as f64,
                10.0 + (k % 20) as f64
            )
        })
        .collect();
    RigConfig::from_layers(None, &[format!("event=[{}]", list.join(", "))])
}

fn main() {
    println!("timeline: n speed events prepared (timeline::events), median of 3");
    let mut last: Option<(usize, f64, usize)> = None;
    for n in [1500, 3000, 6000] {
        let cfg = match timeline(n) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(1);
            }
        };
        let mut times = Vec::new();
        let mut points = 0;
        for _ in 0..3 {
            let t = Instant::now();
            match rigsim::timeline::events(&cfg) {
                Ok(ch) => {
                    times.push(t.elapsed().as_secs_f64());
                    points = ch.iter().map(|c| c.config.rig.speed_profile_hz.len()).sum();
                }
                Err(e) => {
                    eprintln!("{e}");
                    std::process::exit(1);
                }
            }
        }
        let s = median(&mut times);
        print!(
            "  {n:>5} events: {:>7.1} ms, {points:>6} profile points held",
            s * 1e3
        );
        if let Some((m, ms, mp)) = last {
            print!(
                "  (x{:.2} time, x{:.2} points for x{:.0} events)",
                s / ms,
                points as f64 / mp as f64,
                n as f64 / m as f64
            );
        }
        println!();
        last = Some((n, s, points));
    }
}
