//! The small dense kernels of the modal step, written once as plain loops and compiled
//! twice: for the baseline x86-64 (or any other target) and, chosen at run time, for
//! AVX2 + FMA, which doubles the vector width of these loops.

/// A complex vector as separate real and imaginary parts (so the loops vectorize).
#[derive(Debug, Clone)]
pub(crate) struct CVec {
    pub re: Vec<f64>,
    pub im: Vec<f64>,
}

impl CVec {
    pub fn zeros(m: usize) -> CVec {
        CVec {
            re: vec![0.0; m],
            im: vec![0.0; m],
        }
    }
    pub fn from_fn(m: usize, f: impl Fn(usize) -> nalgebra::Complex<f64>) -> CVec {
        let v: Vec<_> = (0..m).map(f).collect();
        CVec {
            re: v.iter().map(|c| c.re).collect(),
            im: v.iter().map(|c| c.im).collect(),
        }
    }
    pub fn len(&self) -> usize {
        self.re.len()
    }
    /// Re(sum self_k z_k)
    pub fn real_dot(&self, z: &CVec) -> f64 {
        self.re
            .iter()
            .zip(&self.im)
            .zip(z.re.iter().zip(&z.im))
            .map(|((a, b), (c, d))| a * c - b * d)
            .sum()
    }
}

/// Rows per block of a [`ModeMajor`] matrix: four AVX2 registers of partial sums.
const ROW_BLOCK: usize = 16;

/// Modes per chunk of [`Kernels::accumulate`]; the mode count is padded to a multiple.
pub(crate) const MODE_CHUNK: usize = 4;

/// A matrix of complex rows over the modes, stored in blocks of [`ROW_BLOCK`] rows, mode-major
/// within a block, so that y = Re(R z) keeps a block's partial sums in registers.
#[derive(Debug, Clone)]
pub(crate) struct ModeMajor {
    pub rows: usize,
    modes: usize,
    re: Vec<f64>,
    im: Vec<f64>,
}

impl ModeMajor {
    pub fn from_rows(rows: &[CVec], modes: usize) -> ModeMajor {
        let blocks = rows.len().div_ceil(ROW_BLOCK);
        let mut re = vec![0.0; blocks * modes * ROW_BLOCK];
        let mut im = vec![0.0; blocks * modes * ROW_BLOCK];
        for (o, row) in rows.iter().enumerate() {
            let (b, l) = (o / ROW_BLOCK, o % ROW_BLOCK);
            for k in 0..modes {
                re[(b * modes + k) * ROW_BLOCK + l] = row.re[k];
                im[(b * modes + k) * ROW_BLOCK + l] = row.im[k];
            }
        }
        ModeMajor {
            rows: rows.len(),
            modes,
            re,
            im,
        }
    }
}

/// Columns over the modes (one per force channel), stored a chunk of [`MODE_CHUNK`] modes at
/// a time with the channels one after another within it, so that w = sum_c u_c col_c keeps
/// a chunk's sums in registers across the channels and writes it once.
#[derive(Debug, Clone)]
pub(crate) struct ChunkMajor {
    channels: usize,
    re: Vec<f64>,
    im: Vec<f64>,
}

impl ChunkMajor {
    /// `columns`, each over the same modes (a multiple of [`MODE_CHUNK`]).
    pub fn from_columns(columns: &[CVec]) -> ChunkMajor {
        let channels = columns.len();
        let modes = columns.first().map_or(0, |c| c.re.len());
        debug_assert_eq!(modes % MODE_CHUNK, 0);
        let mut re = vec![0.0; channels * modes];
        let mut im = vec![0.0; channels * modes];
        for (c, col) in columns.iter().enumerate() {
            for k in 0..modes {
                let at = ((k / MODE_CHUNK) * channels + c) * MODE_CHUNK + k % MODE_CHUNK;
                re[at] = col.re[k];
                im[at] = col.im[k];
            }
        }
        ChunkMajor { channels, re, im }
    }
}

/// The per-mode factors of one step length h.
pub(crate) struct StepFactors {
    /// e^{λh}
    pub decay: CVec,
    /// weight of the forcing at the step's start, h (φ1 − φ2)(λh)
    pub g0: CVec,
    /// weight of the forcing at the step's end, h φ2(λh)
    pub g1: CVec,
}

/// Which compiled version of the kernels to run; chosen once.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Kernels {
    wide: bool,
}

macro_rules! dispatch {
    ($self:ident, $body:ident, $wide:ident ( $($arg:expr),* )) => {{
        #[cfg(target_arch = "x86_64")]
        {
            if $self.wide {
                // SAFETY: `wide` is set only when the CPU reports AVX2 and FMA.
                return unsafe { $wide($($arg),*) };
            }
        }
        $body($($arg),*)
    }};
}

impl Kernels {
    pub fn detect() -> Kernels {
        #[cfg(target_arch = "x86_64")]
        {
            Kernels {
                wide: std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma"),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            Kernels { wide: false }
        }
    }

    /// z1 <- e^{λh} z0 + g0 w0 + g1 w_pred, with w_pred = w0 + r (w0 - w_prev) written out.
    pub fn predict(
        self,
        (z0, z1): (&CVec, &mut CVec),
        w0: &CVec,
        w_prev: &CVec,
        w_pred: &mut CVec,
        f: &StepFactors,
        r: f64,
    ) {
        dispatch!(
            self,
            predict_body,
            predict_wide((z0, z1), w0, w_prev, w_pred, f, r)
        )
    }

    /// z <- z + g1 (w1 - w_pred)
    pub fn correct(self, z: &mut CVec, w1: &CVec, w_pred: &CVec, g1: &CVec) {
        dispatch!(self, correct_body, correct_wide(z, w1, w_pred, g1))
    }

    /// y <- y0 + Re(R z)
    pub fn observe(self, r: &ModeMajor, z: &CVec, y0: &[f64], y: &mut [f64]) {
        dispatch!(self, observe_body, observe_wide(r, z, y0, y))
    }

    /// [Re(a z), Re(b z)] in one pass (for a couple of output rows)
    pub fn dot2(self, a: &CVec, b: &CVec, z: &CVec) -> [f64; 2] {
        dispatch!(self, dot2_body, dot2_wide(a, b, z))
    }

    /// w <- sum over channels c of u_c * inputs[c], for the first `u.len()` channels
    pub fn accumulate(self, inputs: &ChunkMajor, u: &[f64], w: &mut CVec) {
        dispatch!(self, accumulate_body, accumulate_wide(inputs, u, w))
    }

    /// Each ball's angle, rad, and its cosine and sine: the cage angle, the ball's place in
    /// the cage (`off` = cos and sin of j times the spacing) and its slip `psi`, rad.
    pub fn place_balls(
        self,
        cage: BallPlacement,
        off: (&[f64], &[f64]),
        psi: &[f64],
        out: BallsOut,
    ) {
        dispatch!(
            self,
            place_balls_body,
            place_balls_wide(cage, off, psi, out)
        )
    }

    /// The Hertz contact forces of one bearing's balls summed, (f_x, f_y) in N: ball j at
    /// (cos, sin)[j] with the race lowered by `depth_m[j]` under it, the shaft displaced by
    /// (dx, dy) from the pedestal.
    pub fn contacts(self, c: &Contacts, cos: &[f64], sin: &[f64], depth_m: &[f64]) -> [f64; 2] {
        dispatch!(self, contacts_body, contacts_wide(c, cos, sin, depth_m))
    }
}

/// The cage of one bearing at a step: its angle, rad, that angle's cosine and sine, and the
/// balls' spacing in it, rad.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BallPlacement {
    pub cage_rad: f64,
    pub cage_cos: f64,
    pub cage_sin: f64,
    pub spacing_rad: f64,
}

type BallsOut<'a> = (&'a mut [f64], &'a mut [f64], &'a mut [f64]);

#[inline(always)]
fn place_balls_body(
    cage: BallPlacement,
    (off_cos, off_sin): (&[f64], &[f64]),
    psi: &[f64],
    (cos, sin, phi): BallsOut,
) {
    let z = off_cos
        .len()
        .min(off_sin.len())
        .min(psi.len())
        .min(cos.len())
        .min(sin.len())
        .min(phi.len());
    let (cc, sc) = (cage.cage_cos, cage.cage_sin);
    for j in 0..z {
        let (so, co, p) = (off_sin[j], off_cos[j], psi[j]);
        // cos/sin of cage + offset + psi, with psi small (a slip jitter of a fraction of
        // the ball spacing): series to 5th order, branch-free so that it vectorizes; the
        // rare large psi is redone below
        let p2 = p * p;
        let (sp, cp) = (
            p * (1.0 - p2 / 6.0 * (1.0 - p2 / 20.0)),
            1.0 - p2 / 2.0 * (1.0 - p2 / 12.0),
        );
        let c1 = cc * co - sc * so;
        let s1 = sc * co + cc * so;
        cos[j] = c1 * cp - s1 * sp;
        sin[j] = s1 * cp + c1 * sp;
        phi[j] = cage.cage_rad + j as f64 * cage.spacing_rad + p;
    }
    for j in 0..z {
        if psi[j].abs() >= 0.05 {
            let (sp, cp) = psi[j].sin_cos();
            let c1 = cc * off_cos[j] - sc * off_sin[j];
            let s1 = sc * off_cos[j] + cc * off_sin[j];
            cos[j] = c1 * cp - s1 * sp;
            sin[j] = s1 * cp + c1 * sp;
        }
    }
}

/// What the contacts of one bearing share at a step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Contacts {
    pub dx_m: f64,
    pub dy_m: f64,
    pub clearance_m: f64,
    /// k_b, N/m^1.5
    pub hertz_n_per_m1_5: f64,
}

#[inline(always)]
fn contacts_body(c: &Contacts, cos: &[f64], sin: &[f64], depth_m: &[f64]) -> [f64; 2] {
    let z = cos.len().min(sin.len()).min(depth_m.len());
    let (cos, sin, depth_m) = (&cos[..z], &sin[..z], &depth_m[..z]);
    // branch-free partial sums over four lanes, so that it vectorizes
    let force = |cos: f64, sin: f64, depth: f64| -> f64 {
        let d = (c.dx_m * cos + c.dy_m * sin - c.clearance_m - depth).max(0.0);
        c.hertz_n_per_m1_5 * d * d.sqrt()
    };
    let (mut fx, mut fy) = ([0.0f64; 4], [0.0f64; 4]);
    let (cq, sq, dq) = (
        cos.chunks_exact(4),
        sin.chunks_exact(4),
        depth_m.chunks_exact(4),
    );
    let (cr, sr, dr) = (cq.remainder(), sq.remainder(), dq.remainder());
    for ((c4, s4), d4) in cq.zip(sq).zip(dq) {
        for l in 0..4 {
            let f = force(c4[l], s4[l], d4[l]);
            fx[l] += f * c4[l];
            fy[l] += f * s4[l];
        }
    }
    for ((&cj, &sj), &dj) in cr.iter().zip(sr).zip(dr) {
        let f = force(cj, sj, dj);
        fx[0] += f * cj;
        fy[0] += f * sj;
    }
    [
        (fx[0] + fx[1]) + (fx[2] + fx[3]),
        (fy[0] + fy[1]) + (fy[2] + fy[3]),
    ]
}

#[inline(always)]
fn predict_body(
    (z0, z1): (&CVec, &mut CVec),
    w0: &CVec,
    w_prev: &CVec,
    w_pred: &mut CVec,
    f: &StepFactors,
    r: f64,
) {
    let m = z1.len();
    let (xr0, xi0) = (&z0.re[..m], &z0.im[..m]);
    let (zr, zi) = (&mut z1.re[..m], &mut z1.im[..m]);
    let (w0r, w0i) = (&w0.re[..m], &w0.im[..m]);
    let (wpr, wpi) = (&w_prev.re[..m], &w_prev.im[..m]);
    let (wqr, wqi) = (&mut w_pred.re[..m], &mut w_pred.im[..m]);
    let (er, ei) = (&f.decay.re[..m], &f.decay.im[..m]);
    let (ar, ai) = (&f.g0.re[..m], &f.g0.im[..m]);
    let (br, bi) = (&f.g1.re[..m], &f.g1.im[..m]);
    for k in 0..m {
        let qr = w0r[k] + r * (w0r[k] - wpr[k]);
        let qi = w0i[k] + r * (w0i[k] - wpi[k]);
        wqr[k] = qr;
        wqi[k] = qi;
        let (xr, xi) = (xr0[k], xi0[k]);
        zr[k] = er[k] * xr - ei[k] * xi + ar[k] * w0r[k] - ai[k] * w0i[k] + br[k] * qr - bi[k] * qi;
        zi[k] = er[k] * xi + ei[k] * xr + ar[k] * w0i[k] + ai[k] * w0r[k] + br[k] * qi + bi[k] * qr;
    }
}

#[inline(always)]
fn correct_body(z: &mut CVec, w1: &CVec, w_pred: &CVec, g1: &CVec) {
    let m = z.len();
    let (zr, zi) = (&mut z.re[..m], &mut z.im[..m]);
    let (w1r, w1i) = (&w1.re[..m], &w1.im[..m]);
    let (wqr, wqi) = (&w_pred.re[..m], &w_pred.im[..m]);
    let (br, bi) = (&g1.re[..m], &g1.im[..m]);
    for k in 0..m {
        let (dr, di) = (w1r[k] - wqr[k], w1i[k] - wqi[k]);
        zr[k] += br[k] * dr - bi[k] * di;
        zi[k] += br[k] * di + bi[k] * dr;
    }
}

#[inline(always)]
fn observe_body(r: &ModeMajor, z: &CVec, y0: &[f64], y: &mut [f64]) {
    let m = r.modes;
    let (zr, zi) = (&z.re[..m], &z.im[..m]);
    for b in 0..r.rows.div_ceil(ROW_BLOCK) {
        let mut acc = [0.0f64; ROW_BLOCK];
        let block_re = &r.re[b * m * ROW_BLOCK..(b + 1) * m * ROW_BLOCK];
        let block_im = &r.im[b * m * ROW_BLOCK..(b + 1) * m * ROW_BLOCK];
        for (k, (rr, ri)) in block_re
            .chunks_exact(ROW_BLOCK)
            .zip(block_im.chunks_exact(ROW_BLOCK))
            .enumerate()
        {
            let (xr, xi) = (zr[k], zi[k]);
            for l in 0..ROW_BLOCK {
                acc[l] += rr[l] * xr - ri[l] * xi;
            }
        }
        let first = b * ROW_BLOCK;
        let last = (first + ROW_BLOCK).min(r.rows);
        for o in first..last {
            y[o] = y0[o] + acc[o - first];
        }
    }
}

#[inline(always)]
fn dot2_body(a: &CVec, b: &CVec, z: &CVec) -> [f64; 2] {
    debug_assert_eq!(z.len() % MODE_CHUNK, 0);
    let (mut sa, mut sb) = ([0.0f64; MODE_CHUNK], [0.0f64; MODE_CHUNK]);
    // lane l sums the modes l, l + MODE_CHUNK, ...; chunk iterators need no index checks
    fn chunks(v: &[f64]) -> std::slice::ChunksExact<'_, f64> {
        v.chunks_exact(MODE_CHUNK)
    }
    let zs = chunks(&z.re).zip(chunks(&z.im));
    let abs = chunks(&a.re)
        .zip(chunks(&a.im))
        .zip(chunks(&b.re).zip(chunks(&b.im)));
    for ((zr, zi), ((ar, ai), (br, bi))) in zs.zip(abs) {
        for l in 0..MODE_CHUNK {
            sa[l] += ar[l] * zr[l] - ai[l] * zi[l];
            sb[l] += br[l] * zr[l] - bi[l] * zi[l];
        }
    }
    [sa.iter().sum(), sb.iter().sum()]
}

#[inline(always)]
fn accumulate_body(inputs: &ChunkMajor, u: &[f64], w: &mut CVec) {
    // each mode's sum runs over the channels in order from zero (the sums of channel by
    // channel over whole vectors), a chunk's in registers
    let u = &u[..u.len().min(inputs.channels)];
    let block = inputs.channels * MODE_CHUNK;
    if block == 0 {
        // no channels: nothing forces the modes
        w.re.fill(0.0);
        w.im.fill(0.0);
        return;
    }
    let out =
        w.re.chunks_exact_mut(MODE_CHUNK)
            .zip(w.im.chunks_exact_mut(MODE_CHUNK));
    let cols = inputs
        .re
        .chunks_exact(block)
        .zip(inputs.im.chunks_exact(block));
    for ((wr, wi), (br, bi)) in out.zip(cols) {
        let (mut re, mut im) = ([0.0f64; MODE_CHUNK], [0.0f64; MODE_CHUNK]);
        let per_channel = br.chunks_exact(MODE_CHUNK).zip(bi.chunks_exact(MODE_CHUNK));
        for (&uc, (xr, xi)) in u.iter().zip(per_channel) {
            for l in 0..MODE_CHUNK {
                re[l] += uc * xr[l];
                im[l] += uc * xi[l];
            }
        }
        wr.copy_from_slice(&re);
        wi.copy_from_slice(&im);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn predict_wide(
    z: (&CVec, &mut CVec),
    w0: &CVec,
    w_prev: &CVec,
    w_pred: &mut CVec,
    f: &StepFactors,
    r: f64,
) {
    predict_body(z, w0, w_prev, w_pred, f, r)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn correct_wide(z: &mut CVec, w1: &CVec, w_pred: &CVec, g1: &CVec) {
    correct_body(z, w1, w_pred, g1)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn observe_wide(r: &ModeMajor, z: &CVec, y0: &[f64], y: &mut [f64]) {
    observe_body(r, z, y0, y)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dot2_wide(a: &CVec, b: &CVec, z: &CVec) -> [f64; 2] {
    dot2_body(a, b, z)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn accumulate_wide(inputs: &ChunkMajor, u: &[f64], w: &mut CVec) {
    accumulate_body(inputs, u, w)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn place_balls_wide(cage: BallPlacement, off: (&[f64], &[f64]), psi: &[f64], out: BallsOut) {
    place_balls_body(cage, off, psi, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn contacts_wide(c: &Contacts, cos: &[f64], sin: &[f64], depth_m: &[f64]) -> [f64; 2] {
    contacts_body(c, cos, sin, depth_m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Complex;

    fn sample(m: usize, s: f64) -> CVec {
        CVec::from_fn(m, |k| {
            Complex::new((k as f64 * s).sin(), (k as f64 * s * 1.7).cos())
        })
    }

    #[test]
    fn both_compiled_versions_agree_with_plain_complex_arithmetic() {
        let m = 40; // a multiple of MODE_CHUNK, as the rig pads it
        let rows: Vec<CVec> = (0..21).map(|o| sample(m, 0.3 + o as f64)).collect();
        let z = sample(m, 0.71);
        // 21 rows: one full block of 16 and a partial one
        let y0: Vec<f64> = (0..21).map(|o| o as f64).collect();
        for kern in [Kernels { wide: false }, Kernels::detect()] {
            let mut y = [0.0; 21];
            kern.observe(&ModeMajor::from_rows(&rows, m), &z, &y0, &mut y);
            for o in 0..21 {
                let expect = y0[o] + rows[o].real_dot(&z);
                assert!((y[o] - expect).abs() < 1e-12, "{o}: {} vs {expect}", y[o]);
            }
            let (decay, g0, g1) = (sample(m, 0.2), sample(m, 0.5), sample(m, 0.9));
            let (w0, wp) = (sample(m, 1.1), sample(m, 1.3));
            let mut zz = CVec::zeros(m);
            let mut wq = CVec::zeros(m);
            let f = StepFactors {
                decay: decay.clone(),
                g0: g0.clone(),
                g1: g1.clone(),
            };
            kern.predict((&z, &mut zz), &w0, &wp, &mut wq, &f, 0.5);
            let c = |v: &CVec, k: usize| Complex::new(v.re[k], v.im[k]);
            for k in 0..m {
                let q = c(&w0, k) + (c(&w0, k) - c(&wp, k)) * 0.5;
                let e = c(&decay, k) * c(&z, k) + c(&g0, k) * c(&w0, k) + c(&g1, k) * q;
                assert!((c(&zz, k) - e).norm() < 1e-12);
                assert!((c(&wq, k) - q).norm() < 1e-12);
            }
            let d = kern.dot2(&rows[0], &rows[1], &z);
            assert!((d[0] - rows[0].real_dot(&z)).abs() < 1e-12);
            assert!((d[1] - rows[1].real_dot(&z)).abs() < 1e-12);
            let mut w = CVec::zeros(m);
            kern.accumulate(
                &ChunkMajor::from_columns(&rows[..5]),
                &[1.0, -2.0, 0.5, 0.0, 3.0],
                &mut w,
            );
            for k in 0..m {
                let e = c(&rows[0], k) - c(&rows[1], k) * 2.0
                    + c(&rows[2], k) * 0.5
                    + c(&rows[4], k) * 3.0;
                assert!((c(&w, k) - e).norm() < 1e-12);
            }
            // the first channels only, as a steady drive leaves its own out
            kern.accumulate(&ChunkMajor::from_columns(&rows[..5]), &[1.0, -2.0], &mut w);
            for k in 0..m {
                let e = c(&rows[0], k) - c(&rows[1], k) * 2.0;
                assert!((c(&w, k) - e).norm() < 1e-12);
            }
        }
    }

    #[test]
    fn both_compiled_contact_and_ball_kernels_agree_with_the_plain_formulas() {
        // 13 balls: three lanes of four and a remainder; some out of contact
        let z = 13;
        let (cos, sin): (Vec<f64>, Vec<f64>) = (0..z)
            .map(|j| (0.4 + j as f64 * 0.48).sin_cos())
            .map(|(s, c)| (c, s))
            .unzip();
        let depth: Vec<f64> = (0..z)
            .map(|j| if j % 5 == 0 { 3e-6 } else { 0.0 })
            .collect();
        let c = Contacts {
            dx_m: 2e-6,
            dy_m: -8e-6,
            clearance_m: 1e-6,
            hertz_n_per_m1_5: 1.89e10,
        };
        let (mut fx, mut fy) = (0.0, 0.0);
        for j in 0..z {
            let d = c.dx_m * cos[j] + c.dy_m * sin[j] - c.clearance_m - depth[j];
            if d > 0.0 {
                let f = c.hertz_n_per_m1_5 * d.powf(1.5);
                fx += f * cos[j];
                fy += f * sin[j];
            }
        }
        assert!(fx.abs() + fy.abs() > 1.0, "some balls are loaded");
        // a slip above the series' range (0.05 rad) is redone exactly
        let psi: Vec<f64> = (0..z)
            .map(|j| if j == 7 { 0.3 } else { 0.004 * j as f64 - 0.02 })
            .collect();
        let (off_cos, off_sin): (Vec<f64>, Vec<f64>) = (0..z)
            .map(|j| (j as f64 * 0.48).sin_cos())
            .map(|(s, c)| (c, s))
            .unzip();
        let cage = BallPlacement {
            cage_rad: 2.3,
            cage_cos: 2.3f64.cos(),
            cage_sin: 2.3f64.sin(),
            spacing_rad: 0.48,
        };
        for kern in [Kernels { wide: false }, Kernels::detect()] {
            let [gx, gy] = kern.contacts(&c, &cos, &sin, &depth);
            // the sums' order differs: rounding of the largest force only
            assert!((gx - fx).abs() < 1e-9 * fx.abs().max(1.0), "{gx} vs {fx}");
            assert!((gy - fy).abs() < 1e-9 * fy.abs().max(1.0), "{gy} vs {fy}");
            let (mut bc, mut bs, mut bp) = (vec![0.0; z], vec![0.0; z], vec![0.0; z]);
            kern.place_balls(
                cage,
                (&off_cos, &off_sin),
                &psi,
                (&mut bc, &mut bs, &mut bp),
            );
            for j in 0..z {
                let a = 2.3 + j as f64 * 0.48 + psi[j];
                // the 5th-order series of the slip: its error is below psi^7 / 5040
                assert!((bp[j] - a).abs() < 1e-12, "{j}");
                assert!(
                    (bc[j] - a.cos()).abs() < 1e-12,
                    "{j}: {} vs {}",
                    bc[j],
                    a.cos()
                );
                assert!((bs[j] - a.sin()).abs() < 1e-12, "{j}");
            }
        }
    }
}
