//! The live stream of accel blocks into analysis windows, pure: continuity by
//! `first_sample_index`, publisher identity, and a window of whole revolutions that moves
//! by a hop. Gaps, duplicates and restarts are reported and never mixed into a window.
//!
//! ```
//! use rigsim::diag::assembler::{StreamAssembler, WindowSpec};
//! let spec = WindowSpec::new(1.0, 0.5).expect("hop <= window");
//! let mut s = StreamAssembler::new(spec);
//! let block = vec![0.0f32; 4800];
//! for k in 0..10u64 {
//!     assert!(s.push("sim", k * 4800, 48_000.0, &block).is_none());
//! }
//! let w = s.next_window(10.0).expect("a whole second has arrived");
//! assert_eq!(w.samples.len(), 48_000);
//! ```

use std::collections::{HashSet, VecDeque};

/// A bad window or hop, with the rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WindowError {
    #[error("--window {0}: must be a finite number of seconds in (0, 600]")]
    Window(f64),
    #[error("--hop {0}: must be a finite number of seconds > 0")]
    Hop(f64),
    #[error(
        "--hop {hop_s} is longer than --window {window_s}: each analysis would skip data; use a hop <= the window"
    )]
    HopLongerThanWindow { hop_s: f64, window_s: f64 },
}

/// How much signal an analysis sees and how much new signal triggers the next one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowSpec {
    window_s: f64,
    hop_s: f64,
}

impl WindowSpec {
    pub fn new(window_s: f64, hop_s: f64) -> Result<Self, WindowError> {
        if !(window_s.is_finite() && window_s > 0.0 && window_s <= 600.0) {
            return Err(WindowError::Window(window_s));
        }
        if !(hop_s.is_finite() && hop_s > 0.0) {
            return Err(WindowError::Hop(hop_s));
        }
        if hop_s > window_s {
            return Err(WindowError::HopLongerThanWindow { hop_s, window_s });
        }
        Ok(WindowSpec { window_s, hop_s })
    }
    pub fn window_s(&self) -> f64 {
        self.window_s
    }
    pub fn hop_s(&self) -> f64 {
        self.hop_s
    }
}

/// A break in the stream, as the assembler saw it.
#[derive(Debug, Clone, PartialEq)]
pub enum Continuity {
    /// samples are missing; the window starts again after the gap
    Gap { expected: u64, got: u64 },
    /// a new publisher, a stream that went back in time, or a new sample rate
    Restart { expected: u64, got: u64 },
    /// a block already received (or overlapping one); dropped
    Duplicate { first_sample_index: u64 },
    /// blocks of a retired publisher still arrive; dropped (reported once per publisher)
    Ignored { first_sample_index: u64 },
}

/// A window ready for analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// stream index of `samples[0]`
    pub first_sample_index: u64,
    pub samples: Vec<f64>,
    pub sample_rate_hz: f64,
    /// samples that are new since the previous window (the newest hop)
    pub hop: usize,
}

impl Window {
    /// Stream time of the window's end, s.
    pub fn end_s(&self) -> f64 {
        (self.first_sample_index + self.samples.len() as u64) as f64 / self.sample_rate_hz
    }
}

/// Continuity and windowing of one stream. `S` identifies a publisher (its GID on DDS): a
/// new publisher restarts the stream, and late samples of a retired one are dropped.
#[derive(Debug, Clone)]
pub struct StreamAssembler<S> {
    spec: WindowSpec,
    source: Option<S>,
    retired: HashSet<S>,
    /// retired publishers whose late blocks were reported
    reported: HashSet<S>,
    buf: VecDeque<f32>,
    /// stream index of buf[0]
    buf_first: u64,
    expected: Option<u64>,
    since_window: usize,
    received: u64,
    sample_rate_hz: f64,
}

impl<S: Clone + Eq + std::hash::Hash> StreamAssembler<S> {
    pub fn new(spec: WindowSpec) -> Self {
        StreamAssembler {
            spec,
            source: None,
            retired: HashSet::new(),
            reported: HashSet::new(),
            buf: VecDeque::new(),
            buf_first: 0,
            expected: None,
            since_window: 0,
            received: 0,
            sample_rate_hz: 0.0,
        }
    }

    /// Sample rate of the stream, Hz (0 before the first block).
    pub fn sample_rate_hz(&self) -> f64 {
        self.sample_rate_hz
    }
    /// Samples accepted so far.
    pub fn received(&self) -> u64 {
        self.received
    }
    /// False for a retired publisher (its blocks are dropped).
    pub fn accepts(&self, source: &S) -> bool {
        !self.retired.contains(source)
    }

    /// Samples held for the next window.
    pub fn buffered(&self) -> usize {
        self.buf.len()
    }

    fn reset(&mut self, first: u64) {
        self.buf.clear();
        self.buf_first = first;
        self.since_window = 0;
    }

    /// Takes one block; returns the break in continuity it caused, if any.
    pub fn push(
        &mut self,
        source: S,
        first_sample_index: u64,
        sample_rate_hz: f64,
        samples: &[f32],
    ) -> Option<Continuity> {
        if self.retired.contains(&source) {
            return self
                .reported
                .insert(source)
                .then_some(Continuity::Ignored { first_sample_index });
        }
        let mut event = None;
        if let Some(old) = self.source.take_if(|s| *s != source) {
            self.retired.insert(old);
            event = Some(Continuity::Restart {
                expected: self.expected.unwrap_or(0),
                got: first_sample_index,
            });
            self.reset(first_sample_index);
            self.expected = None;
        }
        self.source = Some(source);
        if self.sample_rate_hz != sample_rate_hz {
            if self.sample_rate_hz != 0.0 && event.is_none() {
                event = Some(Continuity::Restart {
                    expected: self.expected.unwrap_or(0),
                    got: first_sample_index,
                });
            }
            self.reset(first_sample_index);
            self.expected = None;
            self.sample_rate_hz = sample_rate_hz;
        }
        match self.expected {
            Some(e) if first_sample_index > e => {
                event = Some(Continuity::Gap {
                    expected: e,
                    got: first_sample_index,
                });
                self.reset(first_sample_index);
            }
            Some(e) if first_sample_index < e => {
                let window = (self.spec.window_s * sample_rate_hz) as u64;
                if first_sample_index + window > e && first_sample_index != 0 {
                    return Some(Continuity::Duplicate { first_sample_index });
                }
                event = Some(Continuity::Restart {
                    expected: e,
                    got: first_sample_index,
                });
                self.reset(first_sample_index);
            }
            None => self.buf_first = first_sample_index,
            _ => {}
        }
        self.expected = Some(first_sample_index + samples.len() as u64);
        self.received += samples.len() as u64;
        self.since_window += samples.len();
        self.buf.extend(samples.iter());
        event
    }

    /// Samples in a window of whole revolutions at `shaft_speed_hz`.
    pub fn window_len(&self, shaft_speed_hz: f64) -> usize {
        let rev = (self.sample_rate_hz / shaft_speed_hz).round().max(1.0) as usize;
        ((self.spec.window_s * shaft_speed_hz).round() as usize).max(1) * rev
    }

    /// The next window when a full one is held and a hop of new data has arrived since the
    /// last. Older samples than the window are let go.
    pub fn next_window(&mut self, shaft_speed_hz: f64) -> Option<Window> {
        if self.sample_rate_hz <= 0.0 || !(shaft_speed_hz.is_finite() && shaft_speed_hz > 0.0) {
            return None;
        }
        let window = self.window_len(shaft_speed_hz);
        while self.buf.len() > window {
            self.buf.pop_front();
            self.buf_first += 1;
        }
        let hop = ((self.spec.hop_s * self.sample_rate_hz) as usize).clamp(1, window);
        if self.buf.len() < window || self.since_window < hop {
            return None;
        }
        self.since_window = 0;
        Some(Window {
            first_sample_index: self.buf_first,
            samples: self.buf.iter().map(|&v| v as f64).collect(),
            sample_rate_hz: self.sample_rate_hz,
            hop,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FS: f64 = 1000.0;
    const N: u64 = 100;

    fn spec() -> WindowSpec {
        // 1 s window, 0.5 s hop at 1 kHz, shaft 10 Hz: 1000 samples, 500 per hop
        WindowSpec::new(1.0, 0.5).unwrap_or_else(|e| panic!("{e}"))
    }

    fn feed(s: &mut StreamAssembler<u8>, src: u8, blocks: std::ops::Range<u64>) -> Vec<Continuity> {
        let x = vec![1.0f32; N as usize];
        blocks.filter_map(|k| s.push(src, k * N, FS, &x)).collect()
    }

    #[test]
    fn a_hop_longer_than_the_window_is_refused() {
        assert_eq!(
            WindowSpec::new(2.0, 4.0),
            Err(WindowError::HopLongerThanWindow {
                hop_s: 4.0,
                window_s: 2.0
            })
        );
        for w in [0.0, -5.0, f64::NAN, 1e9] {
            assert!(matches!(
                WindowSpec::new(w, 0.1),
                Err(WindowError::Window(_))
            ));
        }
        for h in [0.0, -1.0, f64::INFINITY] {
            assert!(matches!(WindowSpec::new(1.0, h), Err(WindowError::Hop(_))));
        }
    }

    #[test]
    fn windows_come_every_hop_once_full() {
        let mut s = StreamAssembler::new(spec());
        assert!(feed(&mut s, 1, 0..9).is_empty());
        assert!(s.next_window(10.0).is_none(), "900 of 1000 samples");
        feed(&mut s, 1, 9..10);
        let w = s.next_window(10.0).unwrap_or_else(|| panic!("full"));
        assert_eq!(
            (w.first_sample_index, w.samples.len(), w.hop),
            (0, 1000, 500)
        );
        assert!((w.end_s() - 1.0).abs() < 1e-12);
        feed(&mut s, 1, 10..14);
        assert!(s.next_window(10.0).is_none(), "400 new samples < hop");
        feed(&mut s, 1, 14..15);
        let w = s.next_window(10.0).unwrap_or_else(|| panic!("a hop later"));
        assert_eq!(w.first_sample_index, 500);
    }

    #[test]
    fn a_gap_is_reported_and_restarts_the_window() {
        let mut s = StreamAssembler::new(spec());
        feed(&mut s, 1, 0..8);
        let ev = feed(&mut s, 1, 10..12);
        assert_eq!(
            ev,
            vec![Continuity::Gap {
                expected: 800,
                got: 1000
            }]
        );
        assert_eq!(s.buffered(), 200, "nothing from before the gap");
        feed(&mut s, 1, 12..20);
        let w = s
            .next_window(10.0)
            .unwrap_or_else(|| panic!("full after the gap"));
        assert_eq!(w.first_sample_index, 1000);
    }

    #[test]
    fn duplicates_are_dropped() {
        let mut s = StreamAssembler::new(spec());
        feed(&mut s, 1, 0..5);
        let ev = feed(&mut s, 1, 3..4);
        assert_eq!(
            ev,
            vec![Continuity::Duplicate {
                first_sample_index: 300
            }]
        );
        assert_eq!(s.buffered(), 500);
        assert_eq!(s.received(), 500);
    }

    #[test]
    fn a_new_publisher_restarts_and_the_old_one_is_ignored() {
        let mut s = StreamAssembler::new(spec());
        feed(&mut s, 1, 0..5);
        // the simulator restarted: a new publisher from sample 0
        let ev = feed(&mut s, 2, 0..2);
        assert_eq!(
            ev,
            vec![Continuity::Restart {
                expected: 500,
                got: 0
            }]
        );
        assert_eq!(s.buffered(), 200);
        // late blocks of the retired publisher change nothing and are reported once
        assert_eq!(
            feed(&mut s, 1, 5..7),
            vec![Continuity::Ignored {
                first_sample_index: 500
            }]
        );
        assert_eq!(s.buffered(), 200);
    }

    #[test]
    fn a_stream_that_goes_back_by_more_than_a_window_restarts() {
        let mut s = StreamAssembler::new(spec());
        feed(&mut s, 1, 20..25);
        let ev = feed(&mut s, 1, 0..1);
        assert_eq!(
            ev,
            vec![Continuity::Restart {
                expected: 2500,
                got: 0
            }]
        );
    }

    #[test]
    fn a_late_start_begins_where_the_stream_is() {
        let mut s = StreamAssembler::new(spec());
        assert!(feed(&mut s, 1, 70..80).is_empty());
        let w = s.next_window(10.0).unwrap_or_else(|| panic!("full"));
        assert_eq!(w.first_sample_index, 7000);
        assert!((w.end_s() - 8.0).abs() < 1e-12);
    }

    #[test]
    fn the_window_holds_whole_revolutions() {
        let mut s = StreamAssembler::new(spec());
        feed(&mut s, 1, 0..1);
        // 7 Hz at 1 kHz: 143 samples per revolution, 7 revolutions in 1 s
        assert_eq!(s.window_len(7.0), 7 * 143);
        assert!(s.next_window(f64::NAN).is_none());
        assert!(s.next_window(0.0).is_none());
    }
}
