//! The linear part's modes: the eigendecomposition, each step level's factors, and the
//! rows that read sensors, the tacho and the full state from the modal coordinates.

use super::*;

/// The diagonalized linear part, prepared once; step factors for dt / 2^level.
pub(super) struct Modal {
    pub(super) levels: Vec<StepFactors>,
    /// per channel: the modal image of its unit force
    pub(super) input: ChunkMajor,
    /// the observations' deviations as Re(R z)
    pub(super) observe: ModeMajor,
    /// the outputs read after every step: each sensor DOF's acceleration and the tacho
    /// DOF's angle deviation (zero row without a tacho DOF)
    pub(super) sensors: Vec<CVec>,
    pub(super) tacho: CVec,
    /// per sensor: its acceleration's direct channel terms
    pub(super) sensor_direct: Vec<Vec<(usize, f64)>>,
    /// rows for the full displacement and velocity (on demand only)
    pub(super) disp: Vec<CVec>,
    pub(super) vel: Vec<CVec>,
    /// the modal coordinates of a state [d; v]: the kept modes' rows of U^-1 (inert
    /// modes' rows zero), for carrying a state into another linearization
    pub(super) project: DMatrix<Complex<f64>>,
}

/// The sensors' rows (without their direct terms) into `sensors` and the tacho deviation
/// (returned) at the modal state `z`.
pub(super) fn read_rows(kern: Kernels, md: &Modal, z: &CVec, sensors: &mut [f64]) -> f64 {
    let [a0, tacho] = kern.dot2(&md.sensors[0], &md.tacho, z);
    sensors[0] = a0;
    // further sensors two at a time (each sum is independent of its partner)
    let last = md.sensors.len() - 1;
    for c in (1..=last).step_by(2) {
        let d = (c + 1).min(last);
        let [a, b] = kern.dot2(&md.sensors[c], &md.sensors[d], z);
        sensors[c] = a;
        sensors[d] = b;
    }
    tacho
}

impl Modal {
    pub(super) fn new(
        a: &DMatrix<f64>,
        h: f64,
        masses: &[f64],
        layout: &ForceLayout,
        sensor_terms: &[Vec<(usize, f64)>],
        tacho_dof: Option<usize>,
    ) -> Result<Modal, RigError> {
        let s = a.nrows();
        let n = s / 2;
        let Eigen { lambda, u, uinv } = eigen(a)?;
        let kept = kept_modes(&lambda)?;
        check_reconstruction(a, h, &u, &uinv, &lambda, &kept)?;
        let pad = Padding {
            real: kept.len(),
            mm: kept.len().div_ceil(MODE_CHUNK) * MODE_CHUNK,
        };
        let levels = step_levels(h, &lambda, &kept, &pad);
        // z_k = (U^-1 x)_k; a unit channel force enters the velocity rows as M^-1 b
        let input: Vec<CVec> = layout
            .inputs
            .iter()
            .map(|b| {
                pad.vec(&|k| {
                    b.iter()
                        .map(|&(i, bi)| uinv[(kept[k].0, n + i)] * (bi / masses[i]))
                        .sum()
                })
            })
            .collect();
        let row = |coeffs: &[(usize, f64)]| -> CVec {
            pad.vec(&|k| {
                let (col, w) = kept[k];
                coeffs
                    .iter()
                    .map(|&(r, c)| u[(r, col)] * (c * w))
                    .sum::<Complex<f64>>()
            })
        };
        let observe_rows: Vec<CVec> = layout
            .observations
            .iter()
            .map(|o| {
                let off = if o.velocity { n } else { 0 };
                let shifted: Vec<(usize, f64)> =
                    o.terms.iter().map(|&(i, c)| (i + off, c)).collect();
                row(&shifted)
            })
            .collect();
        let tacho = match tacho_dof {
            Some(d) => row(&[(d, 1.0)]),
            None => CVec::zeros(pad.mm),
        };
        Ok(Modal {
            levels,
            input: ChunkMajor::from_columns(&input),
            observe: ModeMajor::from_rows(&observe_rows, pad.mm),
            sensors: sensor_rows(sensor_terms, n, &u, &lambda, &kept, &pad),
            tacho,
            sensor_direct: sensor_direct_terms(sensor_terms, layout, masses),
            disp: (0..n).map(|i| row(&[(i, 1.0)])).collect(),
            vel: (0..n).map(|i| row(&[(n + i, 1.0)])).collect(),
            project: DMatrix::from_fn(pad.mm, s, |k, j| {
                if k < pad.real {
                    uinv[(kept[k].0, j)]
                } else {
                    Complex::new(0.0, 0.0)
                }
            }),
        })
    }
}

/// The eigenvalues of A, its mode shapes U and their inverse.
struct Eigen {
    lambda: Vec<Complex<f64>>,
    u: DMatrix<Complex<f64>>,
    uinv: DMatrix<Complex<f64>>,
}

fn eigen(a: &DMatrix<f64>) -> Result<Eigen, RigError> {
    let s = a.nrows();
    let fa = faer::Mat::<f64>::from_fn(s, s, |i, j| a[(i, j)]);
    let eig =
        faer::linalg::solvers::Eigen::new_from_real(fa.as_ref()).map_err(|e| RigError::Modes {
            what: format!("eigendecomposition failed: {e:?}"),
        })?;
    let lambda: Vec<Complex<f64>> = (0..s)
        .map(|i| {
            let c = eig.S().column_vector()[i];
            Complex::new(c.re, c.im)
        })
        .collect();
    let u = DMatrix::from_fn(s, s, |i, j| {
        let c = eig.U()[(i, j)];
        Complex::new(c.re, c.im)
    });
    let uinv = u.clone().try_inverse().ok_or_else(|| RigError::Modes {
        what: "the mode shapes are linearly dependent".into(),
    })?;
    Ok(Eigen { lambda, u, uinv })
}

/// One of each conjugate pair (weight 2: x = 2 Re(u z)), real modes once: (mode, weight).
fn kept_modes(lambda: &[Complex<f64>]) -> Result<Vec<(usize, f64)>, RigError> {
    let kept: Vec<(usize, f64)> = (0..lambda.len())
        .filter_map(|i| match lambda[i].im {
            im if im > 0.0 => Some((i, 2.0)),
            0.0 => Some((i, 1.0)),
            _ => None,
        })
        .collect();
    let pairs = kept.iter().filter(|&&(_, w)| w == 2.0).count();
    let lower = lambda.iter().filter(|l| l.im < 0.0).count();
    if pairs != lower {
        return Err(RigError::Modes {
            what: format!("{pairs} upper but {lower} lower complex eigenvalues"),
        });
    }
    Ok(kept)
}

/// The mode count padded with inert modes (all factors zero) to whole chunks.
struct Padding {
    real: usize,
    mm: usize,
}

impl Padding {
    fn vec(&self, f: &dyn Fn(usize) -> Complex<f64>) -> CVec {
        CVec::from_fn(self.mm, |k| {
            if k < self.real {
                f(k)
            } else {
                Complex::new(0.0, 0.0)
            }
        })
    }
}

/// Each level's step factors: dt / 2^level, the exact decay and the first-order hold's
/// two weights.
fn step_levels(
    h: f64,
    lambda: &[Complex<f64>],
    kept: &[(usize, f64)],
    pad: &Padding,
) -> Vec<StepFactors> {
    (0..=MAX_LEVEL)
        .map(|level| {
            let h = h / (1u32 << level) as f64;
            let g: Vec<(Complex<f64>, Complex<f64>)> = (0..pad.real)
                .map(|k| {
                    let (p1, p2) = phi12(lambda[kept[k].0] * h);
                    ((p1 - p2) * h, p2 * h)
                })
                .collect();
            StepFactors {
                decay: pad.vec(&|k| (lambda[kept[k].0] * h).exp()),
                g0: pad.vec(&|k| g[k].0),
                g1: pad.vec(&|k| g[k].1),
            }
        })
        .collect()
}

/// Each sensor's acceleration row (a single DOF at weight 1 computes exactly what it did
/// as a bare DOF).
fn sensor_rows(
    sensor_terms: &[Vec<(usize, f64)>],
    n: usize,
    u: &DMatrix<Complex<f64>>,
    lambda: &[Complex<f64>],
    kept: &[(usize, f64)],
    pad: &Padding,
) -> Vec<CVec> {
    sensor_terms
        .iter()
        .map(|terms| {
            pad.vec(&|k| {
                let (col, w) = kept[k];
                match terms.as_slice() {
                    [(dof, c)] if *c == 1.0 => u[(n + dof, col)] * lambda[col] * w,
                    _ => terms
                        .iter()
                        .map(|&(dof, c)| u[(n + dof, col)] * (c * lambda[col] * w))
                        .sum(),
                }
            })
        })
        .collect()
}

/// Per sensor, the channels that act on its DOF directly: (channel, acceleration per N).
fn sensor_direct_terms(
    sensor_terms: &[Vec<(usize, f64)>],
    layout: &ForceLayout,
    masses: &[f64],
) -> Vec<Vec<(usize, f64)>> {
    sensor_terms
        .iter()
        .map(|terms| {
            layout
                .inputs
                .iter()
                .enumerate()
                .filter_map(|(ch, b)| {
                    let v: f64 = terms
                        .iter()
                        .filter_map(|&(dof, c)| {
                            b.iter()
                                .find(|&&(i, _)| i == dof)
                                .map(|&(_, bi)| c * bi / masses[dof])
                        })
                        .sum();
                    let touches = terms
                        .iter()
                        .any(|&(dof, _)| b.iter().any(|&(i, _)| i == dof));
                    touches.then_some((ch, v))
                })
                .collect()
        })
        .collect()
}

/// φ1(x) = (e^x − 1)/x and φ2(x) = (e^x − 1 − x)/x², by their series near 0 where the
/// closed forms cancel.
pub(super) fn phi12(x: Complex<f64>) -> (Complex<f64>, Complex<f64>) {
    if x.norm() < 0.25 {
        // φ1 = sum x^k/(k+1)!, φ2 = sum x^k/(k+2)!; 0.25^14/15! is far below f64 precision
        let (mut p1, mut p2) = (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0));
        let mut xk = Complex::new(1.0, 0.0);
        let mut fact = 1.0; // (k+1)!
        for k in 0..14 {
            fact *= (k + 1) as f64;
            p1 += xk / fact;
            p2 += xk / (fact * (k + 2) as f64);
            xk *= x;
        }
        (p1, p2)
    } else {
        let e = x.exp();
        let one = Complex::new(1.0, 0.0);
        ((e - one) / x, (e - one - x) / (x * x))
    }
}

/// Checks the modal propagator against the dense matrix exponential, in units where
/// displacements and velocities / ω_max weigh alike (so neither block hides the other's error).
pub(super) fn check_reconstruction(
    a: &DMatrix<f64>,
    h: f64,
    u: &DMatrix<Complex<f64>>,
    uinv: &DMatrix<Complex<f64>>,
    lambda: &[Complex<f64>],
    kept: &[(usize, f64)],
) -> Result<(), RigError> {
    let s = a.nrows();
    let n = s / 2;
    let dense = (a * h).exp();
    let w_max = lambda.iter().map(|l| l.norm()).fold(1.0, f64::max);
    let scale = |i: usize| if i < n { w_max } else { 1.0 };
    let mut worst = 0.0f64;
    let mut biggest = 0.0f64;
    for i in 0..s {
        for j in 0..s {
            let mut v = 0.0;
            for &(k, w) in kept {
                v += w * (u[(i, k)] * (lambda[k] * h).exp() * uinv[(k, j)]).re;
            }
            let f = scale(i) / scale(j);
            worst = worst.max((v - dense[(i, j)]).abs() * f);
            biggest = biggest.max(dense[(i, j)].abs() * f);
        }
    }
    // round-off through the mode shapes' conditioning gives ~1e-6 here; a defective or
    // nearly defective A gives errors of order one
    if worst.is_nan() || worst > 1e-4 * biggest {
        return Err(RigError::Modes {
            what: format!(
                "modal propagator differs from exp(A dt) by {:.2e} relative",
                worst / biggest
            ),
        });
    }
    Ok(())
}
