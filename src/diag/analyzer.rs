//! The procedure on one stretch of signal, prepared once per sample rate and reused for
//! every window (its FFT plans are kept between runs).

use super::{
    Analysis, Comparison, Component, Confidence, GearIndicators, GearTeeth, Indicators,
    LocalFinding, MaskedGear, Signal, Thresholds, Verdict,
};
use crate::dsp::drs::{DrsParams, drs};
use crate::dsp::envelope::{banded_squared_envelope_spectra, banded_squared_envelope_spectrum};
use crate::dsp::fast_len;
use crate::dsp::gear_metrics::{ForeignLines, gear_indicators};
use crate::dsp::kurtogram::{Band, kurtogram};
use crate::dsp::scf::{Slice, db_difference, slice};
use crate::dsp::stats::kurtosis;
use crate::dsp::{DspError, Plans};

/// Levels of the kurtogram (Antoni's dyadic and 1/3-dyadic split down to fs / 256).
const KURTOGRAM_LEVELS: usize = 6;

/// Slice resolution: 1024 bins at 48 kHz (47 Hz), enough averages in a few seconds.
pub fn slice_nfft(fs: f64) -> usize {
    ((fs / 48_000.0 * 1024.0) as usize)
        .next_power_of_two()
        .max(64)
}

/// Shortest signal the procedure accepts: DRS's need, and at least 2 s for the envelope.
pub fn min_samples(fs: f64) -> usize {
    DrsParams::for_rate(fs).min_len().max((2.0 * fs) as usize)
}

/// The squared envelope spectrum's peak within `tol_frac` of `f` over its median up to
/// 500 Hz.
pub(crate) fn ses_ratio(ses: &[f64], df: f64, f: f64, tol_frac: f64) -> f64 {
    let tol = (f * tol_frac).max(2.0 * df);
    let lo = ((f - tol) / df).floor().max(1.0) as usize;
    let hi = (((f + tol) / df).ceil() as usize).min(ses.len() - 1);
    if lo > hi {
        return 0.0;
    }
    let peak = ses[lo..=hi].iter().cloned().fold(0.0, f64::max);
    let top = ((500.0 / df) as usize).min(ses.len());
    let mut v = ses[1.min(top)..top].to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let med = v.get(v.len() / 2).cloned().unwrap_or(0.0);
    if med > 0.0 { peak / med } else { 0.0 }
}

fn local_kurtosis(x: &[f64], w: usize) -> f64 {
    let k: Vec<f64> = x.chunks_exact(w).map(kurtosis).collect();
    if k.is_empty() {
        return kurtosis(x);
    }
    k.iter().sum::<f64>() / k.len() as f64
}

fn band_mean_coherence(s: &Slice, lo: f64, hi: f64) -> f64 {
    let a = (lo / s.df_hz) as usize;
    let b = ((hi / s.df_hz) as usize).min(s.coherence.len());
    s.coherence[a..b].iter().sum::<f64>() / (b - a).max(1) as f64
}

fn band_mean_db(d: &[f64], df: f64, lo: f64, hi: f64) -> f64 {
    let a = ((lo / df) as usize).max(1);
    let b = ((hi / df) as usize).min(d.len());
    d[a..b].iter().sum::<f64>() / (b - a).max(1) as f64
}

/// The fault lines of one envelope spectrum, each over the spectrum's median.
#[derive(Debug, Clone, Copy, Default)]
struct EnvelopeLines {
    bpfi: f64,
    bpfi_sidebands: f64,
    bpfo: f64,
    bsf2: f64,
    bsf2_sidebands: f64,
    ftf: f64,
    shaft: f64,
}

impl EnvelopeLines {
    fn strongest(&self) -> f64 {
        self.bpfi.max(self.bpfo).max(self.bsf2)
    }
}

/// Whether 2 x BSF stands apart from the race faults' lines (see
/// [`Indicators::ball_line_distinct`]): farther than the search tolerance of both lines.
fn ball_line_distinct(o: &crate::rig::BearingOrders, shaft: f64, tol: f64) -> bool {
    let ball = 2.0 * o.bsf;
    let mut race = vec![
        o.bpfi - 2.0 * shaft,
        o.bpfi - shaft,
        o.bpfi,
        o.bpfi + shaft,
        o.bpfi + 2.0 * shaft,
    ];
    race.extend((1..=3).map(|m| m as f64 * o.bpfo));
    race.iter().all(|&f| (f - ball).abs() > tol * (f + ball))
}

/// Envelope bands beside the wide one: the kurtogram's two most impulsive cells that do not
/// overlap, inside the passband (`top_hz`: above it the filter's transition band, where a
/// few of the largest impacts can out-kurtose the resonance without its ball-pass
/// periodicity; on the angle path the passband at the fastest revolution, above which an
/// order carries signal only while the shaft turns slowly, an on-off the kurtogram would
/// read as impulsiveness) and wide enough to carry BPFI with its sidebands.
fn envelope_bands(kg: &crate::dsp::kurtogram::Kurtogram, top_hz: f64, bpfi_hz: f64) -> Vec<Band> {
    let mut cells: Vec<Band> = kg
        .rows
        .iter()
        .flatten()
        .filter(|b| {
            b.f_high_hz <= top_hz + 1e-9
                && b.kurtosis > 0.5
                && b.f_high_hz - b.f_low_hz >= 4.0 * bpfi_hz
        })
        .copied()
        .collect();
    cells.sort_by(|a, b| b.kurtosis.total_cmp(&a.kurtosis));
    let mut out: Vec<Band> = Vec::new();
    for c in cells {
        if out.len() == 2 {
            break;
        }
        if out
            .iter()
            .all(|o| c.f_high_hz <= o.f_low_hz || c.f_low_hz >= o.f_high_hz)
        {
            out.push(c);
        }
    }
    out
}

/// The procedure with its thresholds and FFT plans, prepared once and run on every window.
#[derive(Debug, Default)]
pub struct Analyzer {
    thresholds: Thresholds,
    plans: Plans,
}

impl Analyzer {
    pub fn new(thresholds: Thresholds) -> Self {
        Analyzer {
            thresholds,
            plans: Plans::new(),
        }
    }

    pub fn thresholds(&self) -> &Thresholds {
        &self.thresholds
    }

    /// The FFT plans, for further analysis of the same signals (the figures).
    pub fn plans(&mut self) -> &mut Plans {
        &mut self.plans
    }

    /// Runs the procedure on `sig`.
    pub fn analyse(&mut self, sig: &Signal) -> Result<Analysis, DspError> {
        analyse(&mut self.plans, sig, &self.thresholds)
    }
}

fn analyse(plans: &mut Plans, sig: &Signal, th: &Thresholds) -> Result<Analysis, DspError> {
    let fs = sig.sample_rate_hz;
    let need = min_samples(fs);
    if sig.samples.len() < need {
        return Err(DspError::TooShort {
            method: "the diagnosis (DRS and envelope analysis)",
            need,
            have: sig.samples.len(),
        });
    }
    let sep = drs(plans, &sig.samples, &DrsParams::for_rate(fs))?;
    let v = sep.valid_from;
    let raw = &sig.samples[v..];
    let res = &sep.residual[v..];
    let nfft = slice_nfft(fs);
    let shaft = sig.shaft_speed_hz;
    let raw_alpha0 = slice(plans, raw, fs, 0.0, nfft)?;
    let raw_shaft = slice(plans, raw, fs, shaft, nfft)?;
    let residual_alpha0 = slice(plans, res, fs, 0.0, nfft)?;
    let residual_shaft = slice(plans, res, fs, shaft, nfft)?;
    let (coh, floor) = shaft_coherence(plans, res, fs, shaft, &residual_shaft)?;
    let orders = sig.orders.at(shaft);
    let Envelope {
        kurtogram: kg,
        band,
        ses,
        df_hz: df,
        lines: l,
    } = envelope(plans, res, sig, &orders)?;
    let tol = LINE_TOLERANCE;
    let lk = local_kurtosis(res, (0.01 * fs) as usize);
    let ind = Indicators {
        residual_local_kurtosis: lk,
        residual_kurtosis: kurtosis(res),
        ses_ratio_bpfi: l.bpfi,
        ses_ratio_bpfi_sidebands: l.bpfi_sidebands,
        ses_ratio_bpfo: l.bpfo,
        ses_ratio_2bsf: l.bsf2,
        ses_ratio_2bsf_sidebands: l.bsf2_sidebands,
        ses_ratio_ftf: l.ftf,
        ball_line_distinct: ball_line_distinct(&orders, shaft, tol),
        ses_ratio_shaft: l.shaft,
        coherence_at_shaft: coh,
        coherence_floor: floor,
        coherence_ratio: if floor > 0.0 { coh / floor } else { 0.0 },
        envelope_band_hz: [band.f_low_hz, band.f_high_hz],
        envelope_band_kurtosis: band.kurtosis,
        pinion: None,
        gear: None,
    };
    let (bearing, bearing_reason) = decide(&ind, th);
    let mut ind = ind;
    (ind.pinion, ind.gear) = gear_averages(plans, sig, &sep, bearing)?;
    let mut findings = Vec::new();
    if bearing.is_fault() {
        findings.push(LocalFinding {
            fault: bearing,
            component: Component::Bearing,
            reason: bearing_reason.clone(),
        });
    }
    let inner_race = matches!(bearing, Verdict::InnerLocalized | Verdict::InnerExtended);
    findings.extend(decide_gear(&ind, sig.gears, inner_race, th));
    let gear_found = findings.iter().any(|f| f.fault == Verdict::GearTooth);
    let gear_masked = masked_gears(&ind, bearing, gear_found, th);
    let (verdict, reason) = channel_verdict(&findings, &gear_masked, bearing, bearing_reason, &ind);
    Ok(Analysis {
        verdict,
        reason,
        findings,
        gear_masked,
        indicators: ind,
        orders,
        separation: sep,
        raw_alpha0,
        raw_shaft,
        residual_alpha0,
        residual_shaft,
        ses,
        ses_df_hz: df,
        kurtogram: kg,
        envelope_band: band,
    })
}

/// The residual's cyclic coherence at the shaft speed and the estimator's floor: the
/// coherence at alphas that are no harmonic of the shaft nor a bearing frequency
/// (irrational multiples of the shaft speed). Both are averaged over 0.5-5 kHz, where an
/// extended fault's cyclostationarity lies (the paper's figure 11d); the band above only
/// dilutes it.
fn shaft_coherence(
    plans: &mut Plans,
    res: &[f64],
    fs: f64,
    shaft: f64,
    residual_shaft: &Slice,
) -> Result<(f64, f64), DspError> {
    let nfft = slice_nfft(fs);
    let (lo, hi) = (500.0, 5000.0f64.min(0.45 * fs));
    let coh = band_mean_coherence(residual_shaft, lo, hi);
    let mut floor = 0.0;
    for m in [0.618_034, std::f64::consts::SQRT_2, std::f64::consts::E] {
        floor += band_mean_coherence(&slice(plans, res, fs, shaft * m, nfft)?, lo, hi) / 3.0;
    }
    Ok((coh, floor))
}

/// Where a bearing line is looked for, as a fraction of its frequency: slip smears the
/// lines by 1-2 %.
const LINE_TOLERANCE: f64 = 0.015;

/// The envelope as the verdict reads it: the kurtogram, the band kept, its squared
/// envelope spectrum (bins of `df_hz`) and the bearing lines in it.
struct Envelope {
    kurtogram: crate::dsp::kurtogram::Kurtogram,
    band: Band,
    ses: Vec<f64>,
    df_hz: f64,
    lines: EnvelopeLines,
}

fn envelope(
    plans: &mut Plans,
    res: &[f64],
    sig: &Signal,
    orders: &crate::rig::BearingOrders,
) -> Result<Envelope, DspError> {
    let fs = sig.sample_rate_hz;
    let shaft = sig.shaft_speed_hz;
    // the kurtogram's transforms span the whole stretch: on its newest fast length (under
    // 6.3 % shorter) they run on radix kernels instead of Bluestein's, and its bands are cut
    // exactly. The envelope spectrum keeps the whole stretch: its ratios read one bin at a
    // line, whose height depends on where the bins fall
    let fast = fast_len(res.len(), 3 << (KURTOGRAM_LEVELS + 1)).unwrap_or(res.len());
    let res_fast = &res[res.len() - fast..];
    let kg = kurtogram(plans, res_fast, fs, KURTOGRAM_LEVELS)?;
    // envelope band: the kurtogram's (wide enough to carry BPFI with its sidebands), unless
    // it finds nothing impulsive (then the band above the gear-dominated range). Only bands
    // inside the anti-alias passband count: above it the signal is the filter's transition
    // band, where a few of the largest impacts can out-kurtose the resonance band without
    // its ball-pass periodicity. On the angle path that passband is the one at the fastest
    // revolution: above it an order carries signal only while the shaft turns slowly, an
    // on-off the kurtogram would read as impulsiveness (a good rig's run-up reached 50-80).
    let passband = crate::daq::ANTI_ALIAS_PASSBAND * fs;
    let limit = sig.band_top_hz.unwrap_or(f64::INFINITY);
    let top = passband.min(limit);
    let wide = Band {
        level: 0.0,
        index: 0,
        f_low_hz: 5_000.0f64.min(0.2 * fs).min(0.5 * limit),
        f_high_hz: (0.46 * fs).min(limit),
        kurtosis: 0.0,
    };
    // the envelope is read in a few bands, and the one whose fault line stands highest is
    // kept: the kurtogram's most impulsive band can hold the impacts of another source
    // or miss the resonance a fault excites best (a 48 kHz inner-race record's best band,
    // 10.5-12 kHz, shows BPFI at 7.5x its median, a band below it 30x)
    let mut bands = envelope_bands(&kg, top, orders.bpfi);
    bands.push(wide);
    let ranges: Vec<(f64, f64)> = bands.iter().map(|b| (b.f_low_hz, b.f_high_hz)).collect();
    let tol = LINE_TOLERANCE;
    let lines = |ses: &[f64], df: f64| {
        let r = |f: f64| ses_ratio(ses, df, f, tol);
        EnvelopeLines {
            bpfi: r(orders.bpfi),
            bpfi_sidebands: 0.5 * (r(orders.bpfi - shaft) + r(orders.bpfi + shaft)),
            bpfo: r(orders.bpfo),
            bsf2: r(2.0 * orders.bsf),
            bsf2_sidebands: 0.5
                * (r(2.0 * orders.bsf - orders.ftf) + r(2.0 * orders.bsf + orders.ftf)),
            ftf: r(orders.ftf),
            shaft: ses_ratio(ses, df, shaft, 0.005),
        }
    };
    // the bands are ranked on the stretch's last power-of-two samples, at most 2^17 (2.7 s
    // at 48 kHz: 0.37 Hz bins, a fifth of the 1.5 % a line is looked for in at 10 Hz), and
    // only the band kept is read on the whole stretch
    let k_best = if bands.len() > 1 {
        let pow2 = (1usize << res.len().ilog2()).min(1 << 17);
        let tail = &res[res.len() - pow2..];
        let df_tail = fs / pow2 as f64;
        banded_squared_envelope_spectra(plans, tail, fs, &ranges)
            .iter()
            .map(|s| lines(s, df_tail).strongest())
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |b, (k, v)| if v > b.1 { (k, v) } else { b },
            )
            .0
    } else {
        0
    };
    let band = bands[k_best];
    let ses = banded_squared_envelope_spectrum(plans, res, fs, band.f_low_hz, band.f_high_hz);
    let df = fs / res.len() as f64;
    let lines = lines(&ses, df);
    Ok(Envelope {
        kurtogram: kg,
        band,
        ses,
        df_hz: df,
        lines,
    })
}

/// The channel's verdict and its reason: the most severe finding's, with the others and the
/// masked gears said after it; without findings, good (or abnormal, which names no
/// component) with the bearing rules' and the gear's reason.
fn channel_verdict(
    findings: &[LocalFinding],
    gear_masked: &[MaskedGear],
    bearing: Verdict,
    bearing_reason: String,
    ind: &Indicators,
) -> (Verdict, String) {
    match findings.iter().max_by_key(|f| f.fault.severity()) {
        Some(top) => {
            let others: Vec<String> = findings
                .iter()
                .filter(|f| *f != top)
                .map(|f| format!("also {}: {}", f.fault, f.reason))
                .collect();
            let mut reason = top.reason.clone();
            for o in others {
                reason += "; ";
                reason += &o;
            }
            for m in gear_masked {
                reason += &format!("; {m}");
            }
            (top.fault, reason)
        }
        None => {
            let gear = ind.pinion.map_or(String::new(), |p| {
                format!(
                    ", gear FM4 {:.1} (repeatability {:.2})",
                    p.fm4, p.repeatability
                )
            });
            // an abnormality names no component: it is the channel's verdict, no finding
            let v = if bearing == Verdict::Abnormal {
                Verdict::Abnormal
            } else {
                Verdict::Good
            };
            (v, bearing_reason + &gear)
        }
    }
}

/// The gear indicators of each shaft's synchronous average (None without gears; the
/// output shaft's only when it turns at another speed). They are taken over what DRS
/// assigns to the gears (the periodic part: a tooth fault is phase-locked, so it is there
/// and not in the residual, while most of the bearings' random impacts that an average of
/// the raw signal would still hold are gone), without the bearings' lines (those that fall
/// on shaft orders, and every harmonic of the bearing fault `bearing` found).
fn gear_averages(
    plans: &mut Plans,
    sig: &Signal,
    sep: &crate::dsp::drs::Separation,
    bearing: Verdict,
) -> Result<(Option<GearIndicators>, Option<GearIndicators>), DspError> {
    let Some(g) = sig.gears else {
        return Ok((None, None));
    };
    let x = &sep.periodic[sep.valid_from..];
    let period = sig.sample_rate_hz / sig.shaft_speed_hz;
    let o = sig.orders;
    // the cage's 0.4 orders would cover every order, and no cage fault is modelled
    let lines = [o.bpfo, o.bpfi, 2.0 * o.bsf];
    let found = match bearing {
        Verdict::InnerLocalized | Verdict::InnerExtended => Some(o.bpfi),
        Verdict::OuterLocalized => Some(o.bpfo),
        Verdict::BallLocalized => Some(2.0 * o.bsf),
        _ => None,
    };
    // the input shaft's bearings turn with the pinion, the output shaft's with the gear
    let ratio = g.gear as f64 / g.pinion as f64;
    let revolutions = (x.len() as f64 / period).max(1.0);
    let foreign = |scale: f64, revs: f64| {
        let mut lines_of: Vec<(f64, f64)> = Vec::new();
        for s in [scale, scale / ratio] {
            lines_of.extend(lines.iter().map(|l| (l * s, 2.0 / revs)));
            lines_of.extend(found.map(|l| (l * s, 0.5)));
        }
        ForeignLines { lines: lines_of }
    };
    let p = gear_indicators(plans, x, period, g.pinion, &foreign(1.0, revolutions)).ok();
    let w = if g.shafts_differ() {
        let f = foreign(ratio, revolutions / ratio);
        gear_indicators(plans, x, period * ratio, g.gear, &f).ok()
    } else {
        None
    };
    Ok((p, w))
}

/// The decision, one rule set for simulated and measured signals:
/// * a race spall is impulsive (10 ms kurtosis) and shows its ball-pass frequency in the
///   envelope, stronger than the other fault lines;
/// * a ball spall shows 2 x BSF, the strongest line, its impacts impulsive or bursty (they
///   come and go as the cage carries the ball through the load zone). Its FTF sidebands are
///   reported, not decisive: read over the 1.5 % a slipping line needs, they stand 2.3-3.2x
///   the envelope's median on every CWRU development record, the healthy one's included;
/// * an extended inner-race fault is cyclostationary at the shaft speed and its residual's
///   power is modulated over the revolution (the paper's mechanism, which a healthy
///   machine's shaft-rate content does not give);
/// * `abnormal`: clearly not healthy, but no fault's signature: a fault line with impulses
///   that fits no rule above, or a strongly shaft-cyclostationary residual without the
///   extended fault's modulation;
/// * otherwise good.
pub fn decide(i: &Indicators, th: &Thresholds) -> (Verdict, String) {
    let impulsive = i.residual_local_kurtosis >= th.impulsive_kurtosis;
    let modulation = i.residual_kurtosis - i.residual_local_kurtosis;
    let bursty = modulation >= th.modulation_kurtosis;
    let race = i.ses_ratio_bpfi.max(i.ses_ratio_bpfo);
    let ball = i.ses_ratio_2bsf;
    if impulsive && race >= th.ses_ratio && race >= ball {
        if i.ses_ratio_bpfi >= i.ses_ratio_bpfo {
            return (
                Verdict::InnerLocalized,
                format!(
                    "impulsive residual (kurtosis {:.1}) with BPFI {:.1}x the envelope median (sidebands {:.1}x)",
                    i.residual_local_kurtosis, i.ses_ratio_bpfi, i.ses_ratio_bpfi_sidebands
                ),
            );
        }
        return (
            Verdict::OuterLocalized,
            format!(
                "impulsive residual (kurtosis {:.1}) with BPFO {:.1}x the envelope median",
                i.residual_local_kurtosis, i.ses_ratio_bpfo
            ),
        );
    }
    // where a race spall's lines fall on 2 x BSF, the ball line must stand twice the race's
    let ball_over = if i.ball_line_distinct {
        race
    } else {
        2.0 * race
    };
    if (impulsive || bursty) && ball >= th.ses_ratio && ball > ball_over {
        return (
            Verdict::BallLocalized,
            format!(
                "2xBSF {:.1}x the envelope median (BPFI {:.1}x, BPFO {:.1}x; FTF sidebands {:.1}x, FTF {:.1}x), residual kurtosis {:.1} (10 ms) / {:.1} (whole)",
                ball,
                i.ses_ratio_bpfi,
                i.ses_ratio_bpfo,
                i.ses_ratio_2bsf_sidebands,
                i.ses_ratio_ftf,
                i.residual_local_kurtosis,
                i.residual_kurtosis
            ),
        );
    }
    if i.coherence_ratio >= th.coherence_ratio && bursty {
        return (
            Verdict::InnerExtended,
            format!(
                "residual cyclostationary at the shaft speed (coherence {:.3}, {:.1}x its floor) and its power modulated over the revolution (kurtosis {:.1} whole, {:.1} over 10 ms) without impulses",
                i.coherence_at_shaft,
                i.coherence_ratio,
                i.residual_kurtosis,
                i.residual_local_kurtosis
            ),
        );
    }
    if (impulsive || bursty) && race.max(ball) >= th.ses_ratio {
        return (
            Verdict::Abnormal,
            format!(
                "a bearing line stands out (BPFI {:.1}x, BPFO {:.1}x, 2xBSF {:.1}x) with bursts (kurtosis {:.1} over 10 ms, {:.1} whole), but fits no fault's signature (a race spall's impacts are impulsive over 10 ms)",
                i.ses_ratio_bpfi,
                i.ses_ratio_bpfo,
                i.ses_ratio_2bsf,
                i.residual_local_kurtosis,
                i.residual_kurtosis
            ),
        );
    }
    if i.coherence_ratio >= th.abnormal_coherence_ratio {
        return (
            Verdict::Abnormal,
            format!(
                "residual strongly cyclostationary at the shaft speed ({:.1}x its floor) but Gaussian over the revolution (kurtosis {:.1} whole, {:.1} over 10 ms) and without a fault line (BPFI {:.1}x, BPFO {:.1}x, 2xBSF {:.1}x): no fault's signature",
                i.coherence_ratio,
                i.residual_kurtosis,
                i.residual_local_kurtosis,
                i.ses_ratio_bpfi,
                i.ses_ratio_bpfo,
                i.ses_ratio_2bsf
            ),
        );
    }
    (
        Verdict::Good,
        format!(
            "no bearing signature: BPFI {:.1}x, BPFO {:.1}x, 2xBSF {:.1}x, shaft-speed coherence {:.1}x its floor, kurtosis {:.1} (10 ms) / {:.1} (whole)",
            i.ses_ratio_bpfi,
            i.ses_ratio_bpfo,
            i.ses_ratio_2bsf,
            i.coherence_ratio,
            i.residual_local_kurtosis,
            i.residual_kurtosis
        ),
    )
}

/// How sure `v`, decided on `i`, is (see [`Confidence`]).
pub fn confidence(v: Verdict, i: &Indicators, th: &Thresholds) -> Confidence {
    let line = |x: f64| x / th.ses_ratio;
    let imp = i.residual_local_kurtosis / th.impulsive_kurtosis;
    let bursts = (i.residual_kurtosis - i.residual_local_kurtosis) / th.modulation_kurtosis;
    let fm4 = i
        .pinion
        .map_or(0.0, |p| p.fm4)
        .max(i.gear.map_or(0.0, |g| g.fm4));
    let margin = match v {
        Verdict::InnerLocalized => line(i.ses_ratio_bpfi).min(imp),
        Verdict::OuterLocalized => line(i.ses_ratio_bpfo).min(imp),
        Verdict::BallLocalized => line(i.ses_ratio_2bsf).min(imp.max(bursts)),
        Verdict::InnerExtended => (i.coherence_ratio / th.coherence_ratio).min(bursts),
        Verdict::GearTooth => fm4 / th.gear_fm4,
        Verdict::Abnormal | Verdict::InvalidData => 0.0,
        Verdict::Good => {
            let race = line(i.ses_ratio_bpfi.max(i.ses_ratio_bpfo)).min(imp);
            let ball = line(i.ses_ratio_2bsf).min(imp.max(bursts));
            let ext = (i.coherence_ratio / th.coherence_ratio).min(bursts);
            let closest = race
                .max(ball)
                .max(ext)
                .max(i.coherence_ratio / th.abnormal_coherence_ratio);
            if closest > 0.0 {
                1.0 / closest
            } else {
                f64::INFINITY
            }
        }
    };
    let mut c = Confidence::of_margin(margin.min(1e6));
    if matches!(v, Verdict::Abnormal | Verdict::InvalidData) {
        c.level = "low";
    }
    c
}

/// The gear decision: a shaft's synchronous average with a once-per-revolution event (FM4
/// above its threshold) that repeats in the even and the odd revolutions is a tooth fault
/// on that shaft's gear; beside an inner-race finding (`inner_race`) the event must stand
/// higher. With both shafts at one speed the averages are one, and the tooth's gear cannot
/// be told.
pub fn decide_gear(
    i: &Indicators,
    gears: Option<GearTeeth>,
    inner_race: bool,
    th: &Thresholds,
) -> Option<LocalFinding> {
    let gears = gears?;
    let fm4 = if inner_race {
        th.gear_fm4_beside_inner_race
    } else {
        th.gear_fm4
    };
    let found = |g: &Option<GearIndicators>| {
        g.filter(|g| g.fm4 >= fm4 && g.repeatability >= th.gear_repeatability)
    };
    let (component, g) = match (found(&i.pinion), found(&i.gear)) {
        (Some(p), Some(w)) if w.fm4 > p.fm4 => (Component::Gear, w),
        (Some(p), _) if gears.shafts_differ() => (Component::Pinion, p),
        (Some(p), _) => (Component::PinionOrGear, p),
        (None, Some(w)) => (Component::Gear, w),
        (None, None) => return None,
    };
    Some(LocalFinding {
        fault: Verdict::GearTooth,
        component,
        reason: format!(
            "a once-per-revolution event in the {} shaft's synchronous average (FM4 {:.1}, NA4 {:.1}, SER {:.2}, repeatability {:.2}) at {:.0} deg",
            if component == Component::Gear {
                "output"
            } else {
                "input"
            },
            g.fm4,
            g.na4,
            g.ser,
            g.repeatability,
            g.event_angle_deg
        ),
    })
}

/// The gears a bearing finding keeps this channel from checking.
///
/// A localized bearing fault's slipping impacts are not locked to the shaft, but what is
/// left of them in the shaft's synchronous average can outweigh a tooth's event many times
/// over: at the default rig's sensor a 0.8 mm outer spall's content below 1.6 kHz is 9 dB
/// above the whole gear signal's, and a 2 mm crack beside a 0.2-0.8 mm outer spall reads
/// FM4 2-3 (tuning seeds 6611-6632). Such an average is the bearing's, not the gear's: its
/// even and odd revolutions disagree (repeatability below `gear_repeatability`; a good
/// gear's own tooth pattern gives 0.9 there, a crack's 0.99, a localized spall's leftovers
/// -0.7 to 0.5). An inner-race fault turns with the shaft and leaves its own synchronous
/// trace, which raises the bar a tooth's event must clear to `gear_fm4_beside_inner_race`.
/// Either way a tooth fault below that would not show, and the summary says so instead of
/// letting the gear pass as good. Nothing is masked when a gear fault was found or no
/// bearing fault was.
///
/// `bearing` is the bearing fault found, on this channel or on another of the recording
/// (its leftovers reach every channel). The output shaft has an average of its own only
/// when it turns at another speed, so the averages present name the gears.
pub fn masked_gears(
    i: &Indicators,
    bearing: Verdict,
    gear_found: bool,
    th: &Thresholds,
) -> Vec<MaskedGear> {
    if gear_found || !bearing.is_bearing() {
        return Vec::new();
    }
    let inner_race = matches!(bearing, Verdict::InnerLocalized | Verdict::InnerExtended);
    let shafts = [
        (
            if i.gear.is_some() {
                Component::Pinion
            } else {
                Component::PinionOrGear
            },
            "input",
            i.pinion,
        ),
        (Component::Gear, "output", i.gear),
    ];
    shafts
        .into_iter()
        .filter_map(|(component, shaft, g)| {
            let g = g?;
            let reason = if g.repeatability < th.gear_repeatability {
                format!(
                    "the {shaft} shaft's synchronous average holds the {bearing} fault's leftovers, not the gear's pattern (its even and odd revolutions agree by {:.2}, a gear's by {:.2} or more), so a tooth fault there would not show",
                    g.repeatability, th.gear_repeatability
                )
            } else if inner_race {
                format!(
                    "the {bearing} fault turns with the {shaft} shaft and fills its synchronous average (FM4 {:.1}): beside it a tooth fault shows only from FM4 {:.1}",
                    g.fm4, th.gear_fm4_beside_inner_race
                )
            } else {
                return None;
            };
            Some(MaskedGear { component, reason })
        })
        .collect()
}

/// dB differences of the four slices against a baseline analysis.
pub fn compare(a: &Analysis, base: &Analysis, fs: f64) -> Comparison {
    let df = a.raw_alpha0.df_hz;
    let d = |x: &Slice, y: &Slice| db_difference(&x.s, &y.s);
    let (r0, rs, e0, es) = (
        d(&a.raw_alpha0, &base.raw_alpha0),
        d(&a.raw_shaft, &base.raw_shaft),
        d(&a.residual_alpha0, &base.residual_alpha0),
        d(&a.residual_shaft, &base.residual_shaft),
    );
    let top = 0.46 * fs;
    Comparison {
        raw_alpha0_below_5khz_db: band_mean_db(&r0, df, 100.0, 5000.0),
        raw_alpha0_above_5khz_db: band_mean_db(&r0, df, 5000.0, top),
        raw_shaft_below_5khz_db: band_mean_db(&rs, df, 100.0, 5000.0),
        raw_shaft_above_5khz_db: band_mean_db(&rs, df, 5000.0, top),
        residual_alpha0_below_5khz_db: band_mean_db(&e0, df, 100.0, 5000.0),
        residual_alpha0_above_5khz_db: band_mean_db(&e0, df, 5000.0, top),
        residual_shaft_below_5khz_db: band_mean_db(&es, df, 100.0, 5000.0),
        residual_shaft_above_5khz_db: band_mean_db(&es, df, 5000.0, top),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bearing_finding_that_fills_the_average_masks_the_gears() {
        let th = Thresholds::default();
        // an outer spall's leftovers: even and odd revolutions disagree (-0.22 on tuning
        // seed 6611 beside a 2 mm crack)
        let m = masked_gears(
            &Indicators::with_pinion(2.6, -0.22),
            Verdict::OuterLocalized,
            false,
            &th,
        );
        assert_eq!(m.len(), 1, "{m:?}");
        assert_eq!(m[0].component, Component::PinionOrGear);
        assert!(m[0].reason.contains("outer-localized"), "{}", m[0].reason);
        // an extended inner-race fault repeats with the shaft (0.96 on the tuning seeds):
        // checked, but only against the raised bar, and the reason says which
        let m = masked_gears(
            &Indicators::with_pinion(3.1, 0.96),
            Verdict::InnerExtended,
            false,
            &th,
        );
        assert_eq!(m.len(), 1, "{m:?}");
        assert!(m[0].reason.contains("15.0"), "{}", m[0].reason);
        // nothing masked: a good bearing, a gear fault found, no gears, or an outer spall
        // whose average still repeats (a bigger tooth event than its leftovers)
        let no_gears = Indicators {
            pinion: None,
            ..Indicators::with_pinion(3.0, -0.2)
        };
        for (v, found, i) in [
            (Verdict::Good, false, Indicators::with_pinion(3.0, -0.2)),
            (
                Verdict::OuterLocalized,
                true,
                Indicators::with_pinion(3.0, -0.2),
            ),
            (Verdict::OuterLocalized, false, no_gears),
            (
                Verdict::OuterLocalized,
                false,
                Indicators::with_pinion(3.0, 0.9),
            ),
        ] {
            let m = masked_gears(&i, v, found, &th);
            assert!(m.is_empty(), "{v} found {found} {:?}: {m:?}", i.pinion);
        }
        // a 32:40 pair (the output shaft has its own average) names each shaft's gear
        let mut i = Indicators::with_pinion(2.6, -0.3);
        i.gear = i.pinion;
        let m = masked_gears(&i, Verdict::OuterLocalized, false, &th);
        let names: Vec<&str> = m.iter().map(|g| g.component.as_str()).collect();
        assert_eq!(names, ["pinion", "gear"]);
    }
}
