//! Orthonormal vertex frames and the rotation `R_i` carrying rest directions to pose directions (docs/method.md §5).
//!
//! `frames` mode: `F = [t b n]` from the wedge-sum normal and the anchor spoke's tangent projection, `R = F F̂ᵀ`.
//! `fit` mode: the rotation closest to the spoke cross-covariance `C = Σ e_k ê_kᵀ + ℓ² n n̂ᵀ` (Kabsch), computed
//! with Horn's quaternion method, which returns a proper rotation directly.

use crate::decal::EPS;
use glam::{DMat3, DQuat, DVec3};

/// Unnormalised star normal `Σ e_k × e_{k+1}` over consecutive non-degenerate spokes (cyclic for interior stars).
#[inline]
pub fn wedge_normal(spokes: &[DVec3], degenerate: &[bool], boundary: bool) -> DVec3 {
    let mut sum = DVec3::ZERO;
    let mut first = None;
    let mut previous: Option<DVec3> = None;
    for (e, d) in spokes.iter().zip(degenerate) {
        if *d {
            continue;
        }
        if let Some(p) = previous {
            sum += p.cross(*e);
        } else {
            first = Some(*e);
        }
        previous = Some(*e);
    }
    if let (false, Some(p), Some(f)) = (boundary, previous, first) {
        sum += p.cross(f);
    }
    sum
}

pub use crate::polygon::newell_normal;

/// Unit normal of a star: the wedge sum, else `fallback()` (Newell sum of incident faces, A11), or `None` when both
/// vanish (`‖n‖ ≤ ε ℓ²`, A26/A29).
#[inline]
pub fn star_normal(wedge: DVec3, mean_length: f64, fallback: impl FnOnce() -> DVec3) -> Option<DVec3> {
    let tiny = EPS * mean_length * mean_length;
    let tiny2 = tiny * tiny;
    let n = if wedge.length_squared() > tiny2 { wedge } else { fallback() };
    let len2 = n.length_squared();
    (len2 > tiny2).then(|| n * (1.0 / len2.sqrt()))
}

/// Orthonormal frame `[t b n]` from a unit normal and the anchor spoke, or `None` when the anchor spoke is degenerate
/// or parallel to the normal (A29).
#[inline]
pub fn frame(normal: DVec3, anchor: DVec3, mean_length: f64) -> Option<DMat3> {
    let tangent = anchor - anchor.dot(normal) * normal;
    let len = tangent.length();
    if len <= EPS * mean_length {
        return None;
    }
    let t = tangent * (1.0 / len);
    Some(DMat3::from_cols(t, normal.cross(t), normal))
}

/// Rotation `R` maximising `tr(Rᵀ C)` for the cross-covariance `C = Σ target·sourceᵀ` (Kabsch).
///
/// `c` holds `C` column-major (`c.col(j)[i] = Σ target_i source_j`). Always proper (det +1); identity for `C = 0`.
/// When `det C > 0` the answer is the orthogonal polar factor of `C`, found by Higham's scaled Newton iteration
/// `X ← ½(γX + X⁻ᵀ/γ)` (quadratic convergence, a few 3×3 inverses); otherwise (a reflection or a rank-deficient `C`)
/// by Horn's quaternion eigenvector, which handles the sign.
pub fn fit_rotation(c: DMat3) -> DMat3 {
    let scale = c.to_cols_array().iter().map(|x| x * x).sum::<f64>().sqrt();
    if scale == 0.0 || !scale.is_finite() {
        return DMat3::IDENTITY;
    }
    if c.determinant() > 1e-9 * scale * scale * scale {
        let mut x = c * (1.0 / scale);
        for _ in 0..30 {
            let inv_t = x.inverse().transpose();
            let frob = |m: DMat3| m.to_cols_array().iter().map(|v| v * v).sum::<f64>().sqrt();
            let gamma = (frob(inv_t) / frob(x)).sqrt();
            let next = (x * gamma + inv_t * (1.0 / gamma)) * 0.5;
            let change = frob(next - x);
            x = next;
            if change < 1e-14 {
                return x;
            }
        }
        if x.is_finite() && (x.determinant() - 1.0).abs() < 1e-9 {
            return x;
        }
    }
    horn_rotation(c)
}

/// Newton steps of [`fit_rotation_near`] before it falls back to [`fit_rotation`].
const NEAR_STEPS: usize = 8;

/// [`fit_rotation`] from a rotation `start` near the answer (a neighbouring patch's fit): Newton's method for the
/// maximum of `tr(Rᵀ C)` over rotations, whose maximiser is the orthogonal polar factor of `C` when `det C > 0`.
/// With `M = R₀ᵀ C = S + [a]×` (`S` symmetric) the step `R ← R₀ exp([ω]×)` solves `(tr S · I − S) ω = 2a`; that
/// Hessian is positive definite only near the maximum (indefinite at the other critical points), so the answer is
/// taken only when it was at every step and a step turned `R` by less than `fit_rotation`'s threshold; otherwise
/// (a far start, a reflection or rank-deficient `C`, no convergence in [`NEAR_STEPS`]) the cold `fit_rotation`.
/// The same rotation as `fit_rotation` to round-off, in one to three steps from a close start.
pub fn fit_rotation_near(c: DMat3, start: DQuat) -> DQuat {
    let scale = c.to_cols_array().iter().map(|x| x * x).sum::<f64>().sqrt();
    let cold = || DQuat::from_mat3(&fit_rotation(c)).normalize();
    if scale == 0.0 || !scale.is_finite() || c.determinant() <= 1e-9 * scale * scale * scale || !start.is_finite() {
        return cold();
    }
    let mut q = start.normalize();
    for _ in 0..NEAR_STEPS {
        let m = DMat3::from_quat(q).transpose() * c;
        let (mx, my, mz) = (m.x_axis, m.y_axis, m.z_axis); // columns: m.col(j)[i] = M_ij
        let tr = mx.x + my.y + mz.z;
        let h = DMat3::from_cols(
            DVec3::new(tr - mx.x, -0.5 * (my.x + mx.y), -0.5 * (mz.x + mx.z)),
            DVec3::new(-0.5 * (mx.y + my.x), tr - my.y, -0.5 * (mz.y + my.z)),
            DVec3::new(-0.5 * (mx.z + mz.x), -0.5 * (my.z + mz.y), tr - mz.z),
        );
        // 2a: the skew part of M, (M₂₁ − M₁₂, M₀₂ − M₂₀, M₁₀ − M₀₁).
        let g = DVec3::new(my.z - mz.y, mz.x - mx.z, mx.y - my.x);
        let minor = h.x_axis.x * h.y_axis.y - h.y_axis.x * h.x_axis.y;
        let det = h.determinant();
        if !(h.x_axis.x > 0.0 && minor > 0.0 && det > 1e-12 * scale * scale * scale) {
            return cold();
        }
        let omega = h.inverse() * g;
        let turn2 = 2.0 * omega.length_squared();
        let v = 0.5 * omega;
        q = (q * DQuat::from_xyzw(v.x, v.y, v.z, 1.0)).normalize();
        if turn2 < 1e-20 {
            return q;
        }
    }
    cold()
}

/// Horn's (1987) closed-form rotation: the unit quaternion of the largest eigenvalue of his symmetric 4×4 matrix.
fn horn_rotation(c: DMat3) -> DMat3 {
    // S_ab = Σ source_a target_b = C[b][a] (row b, column a) = c.col(a)[b].
    let s = |a: usize, b: usize| c.col(a)[b];
    let (sxx, sxy, sxz) = (s(0, 0), s(0, 1), s(0, 2));
    let (syx, syy, syz) = (s(1, 0), s(1, 1), s(1, 2));
    let (szx, szy, szz) = (s(2, 0), s(2, 1), s(2, 2));
    let n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    if c.to_cols_array().iter().all(|x| *x == 0.0) {
        return DMat3::IDENTITY;
    }
    let q = largest_eigenvector4(n);
    let quat = DQuat::from_xyzw(q[1], q[2], q[3], q[0]);
    if !quat.is_finite() || quat.length_squared() < 0.5 {
        return DMat3::IDENTITY;
    }
    DMat3::from_quat(quat.normalize())
}

/// Eigenvector of the largest eigenvalue of a symmetric 4×4 matrix (cyclic Jacobi).
fn largest_eigenvector4(mut a: [[f64; 4]; 4]) -> [f64; 4] {
    let mut v = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];
    let scale: f64 = a.iter().flatten().map(|x| x.abs()).sum::<f64>().max(f64::MIN_POSITIVE);
    for _sweep in 0..16 {
        let off: f64 = (0..4).flat_map(|p| (p + 1..4).map(move |q| (p, q))).map(|(p, q)| a[p][q] * a[p][q]).sum();
        if off.sqrt() <= 1e-15 * scale {
            break;
        }
        for p in 0..4 {
            for q in p + 1..4 {
                if a[p][q].abs() <= 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for row in a.iter_mut() {
                    let (akp, akq) = (row[p], row[q]);
                    row[p] = c * akp - s * akq;
                    row[q] = s * akp + c * akq;
                }
                let (row_p, row_q) = (a[p], a[q]);
                for k in 0..4 {
                    a[p][k] = c * row_p[k] - s * row_q[k];
                    a[q][k] = s * row_p[k] + c * row_q[k];
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    let best = (1..4).fold(0, |b, i| if a[i][i] > a[b][b] { i } else { b });
    [v[0][best], v[1][best], v[2][best], v[3][best]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fit_from_a_near_rotation_is_the_cold_fit() {
        let mut seed = 3u64;
        let mut rand = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..500 {
            let r = DQuat::from_xyzw(rand(), rand(), rand(), rand()).normalize();
            let noise = DMat3::from_cols_array(&std::array::from_fn(|_| 0.3 * rand()));
            let c = DMat3::from_quat(r) * DMat3::from_diagonal(DVec3::new(3.0, 2.0, 1.0) + 0.5 * rand()) + noise;
            let cold = fit_rotation(c);
            for angle in [0.0, 0.05, 0.3, 1.5, 3.0] {
                let start = r * DQuat::from_axis_angle(DVec3::new(rand(), rand(), rand()).normalize(), angle);
                let near = DMat3::from_quat(fit_rotation_near(c, start));
                let err = (near - cold).to_cols_array().iter().map(|x| x.abs()).fold(0.0, f64::max);
                assert!(err < 1e-12, "angle {angle}: {err}");
            }
        }
        // A reflection: the cold fit's Horn branch, a proper rotation.
        let reflected = fit_rotation_near(DMat3::from_diagonal(DVec3::new(1.0, 1.0, -1.0)), DQuat::IDENTITY);
        assert!((DMat3::from_quat(reflected).determinant() - 1.0).abs() < 1e-12);
    }

    fn spokes() -> Vec<DVec3> {
        vec![
            DVec3::new(1.0, 0.1, 0.3),
            DVec3::new(0.2, 0.9, -0.2),
            DVec3::new(-1.3, 0.2, 0.4),
            DVec3::new(-0.1, -0.8, 0.1),
        ]
    }

    #[test]
    fn fit_rotation_recovers_a_rigid_rotation() {
        let q = DQuat::from_axis_angle(DVec3::new(0.3, -1.0, 0.4).normalize(), 2.4);
        let r = DMat3::from_quat(q);
        let src = spokes();
        let mut c = DMat3::ZERO;
        for s in &src {
            let t = r * *s;
            c += DMat3::from_cols(t * s.x, t * s.y, t * s.z);
        }
        let fit = fit_rotation(c);
        assert!((fit - r).to_cols_array().iter().all(|x| x.abs() < 1e-12), "{fit:?} vs {r:?}");
    }

    #[test]
    fn polar_newton_and_horn_agree_on_a_noisy_star() {
        let q = DMat3::from_quat(DQuat::from_axis_angle(DVec3::new(0.3, -1.0, 0.4).normalize(), 2.4));
        let mut c = DMat3::ZERO;
        for (k, s) in spokes().iter().enumerate() {
            let t = q * *s + 0.1 * DVec3::new(k as f64 - 1.5, 0.4, -0.2 * k as f64);
            c += DMat3::from_cols(t * s.x, t * s.y, t * s.z);
        }
        c += DMat3::from_cols(q.z_axis * 0.0, q.z_axis * 0.0, q.z_axis * 0.8); // normal regulariser n n̂ᵀ
        assert!(c.determinant() > 0.0);
        let (newton, horn) = (fit_rotation(c), horn_rotation(c));
        assert!((newton - horn).to_cols_array().iter().all(|x| x.abs() < 1e-12), "{newton:?} vs {horn:?}");
        assert!((newton.determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn fit_rotation_of_a_reflection_is_proper() {
        let src = spokes();
        let mut c = DMat3::ZERO;
        for s in &src {
            let t = DVec3::new(s.x, s.y, -s.z);
            c += DMat3::from_cols(t * s.x, t * s.y, t * s.z);
        }
        assert!((fit_rotation(c).determinant() - 1.0).abs() < 1e-12);
        assert_eq!(fit_rotation(DMat3::ZERO), DMat3::IDENTITY);
    }

    #[test]
    fn frames_rotate_with_the_star() {
        let e = spokes();
        let deg = [false; 4];
        let n = star_normal(wedge_normal(&e, &deg, false), 1.0, || DVec3::ZERO).unwrap();
        let f = frame(n, e[0], 1.0).unwrap();
        let q = DMat3::from_quat(DQuat::from_axis_angle(DVec3::new(1.0, 1.0, 0.0).normalize(), 0.9));
        let moved: Vec<DVec3> = e.iter().map(|s| q * *s).collect();
        let n2 = star_normal(wedge_normal(&moved, &deg, false), 1.0, || DVec3::ZERO).unwrap();
        let f2 = frame(n2, moved[0], 1.0).unwrap();
        let r = f2 * f.transpose();
        assert!((r - q).to_cols_array().iter().all(|x| x.abs() < 1e-13));
    }

    #[test]
    fn degenerate_normal_and_anchor_are_reported() {
        assert!(star_normal(DVec3::ZERO, 1.0, || DVec3::ZERO).is_none());
        assert!(frame(DVec3::Z, DVec3::new(0.0, 0.0, 2.0), 1.0).is_none());
        let planar = newell_normal([DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y]);
        assert!((planar - DVec3::new(0.0, 0.0, 2.0)).length() < 1e-15);
    }
}
