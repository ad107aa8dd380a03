//! Local transforms from `xformOpOrder` (openusd 0.6.0 computes none), for what [`crate::input::skel`] needs: the
//! transform from a skeleton's space into a skinned mesh's space, both below their common ancestor.
//!
//! Ops as `UsdGeomXformOp` defines them: `translate`, `scale`, `rotateX|Y|Z`, the six `rotateXYZ`… orders (angles
//! in degrees, the first axis applied first), `orient` (a quaternion) and `transform` (a matrix), each with an
//! optional `:suffix` and the `!invert!` prefix. The local transform (row vectors, as USD) is
//! `M = op_last · … · op_first`: the last op in `xformOpOrder` applies to points first. Ops must hold one value (a
//! default, or a single time sample); `!resetXformStack!` and animated ops are refused by the caller's message.

use crate::error::{Error, Result};
use crate::input::read::Input;
use openusd::sdf::{self, Value};

/// A row-major 4×4 matrix (row vectors: `p' = p · M`).
pub type M4 = [f64; 16];

/// The identity.
pub const IDENTITY: M4 = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];

/// `a · b` with Pixar's summation order (`GfMatrix4d::operator*`).
pub fn mul(a: &M4, b: &M4) -> M4 {
    let mut out = [0.0; 16];
    for i in 0..4 {
        for j in 0..4 {
            out[i * 4 + j] =
                a[i * 4] * b[j] + a[i * 4 + 1] * b[4 + j] + a[i * 4 + 2] * b[8 + j] + a[i * 4 + 3] * b[12 + j];
        }
    }
    out
}

/// The inverse, `None` when singular.
pub fn inverse(m: &M4) -> Option<M4> {
    openusd::gf::Matrix4d(*m).inverse().map(|i| i.0)
}

/// The transform from the space of prim `from` into the space of prim `to` (each's local space, including its own
/// ops), through their common ancestor: `local(from → common) · inverse(local(to → common))`. `Ok(None)` when it
/// is the identity (no op authored on either side).
pub fn between(input: &Input, from: &sdf::Path, to: &sdf::Path) -> Result<Option<M4>> {
    let common: Vec<sdf::Path> = from.ancestors_below_root().filter(|p| to.has_prefix(p)).collect();
    let chain = |end: &sdf::Path| -> Result<Option<M4>> {
        let mut m: Option<M4> = None;
        for p in end.ancestors_below_root() {
            if common.contains(&p) {
                break;
            }
            if let Some(local) = local(input, &p)? {
                m = Some(match m {
                    Some(below) => mul(&below, &local),
                    None => local,
                });
            }
        }
        Ok(m)
    };
    let (f, t) = (chain(from)?, chain(to)?);
    let t_inv = match t {
        Some(t) => Some(inverse(&t).ok_or_else(|| {
            Error::attribute(&input.file, to.as_str(), "xformOpOrder", "the transform below the SkelRoot is singular")
        })?),
        None => None,
    };
    Ok(match (f, t_inv) {
        (None, None) => None,
        (Some(f), None) => Some(f),
        (None, Some(t)) => Some(t),
        (Some(f), Some(t)) => Some(mul(&f, &t)),
    })
}

/// The local transform of the prim at `path`, `None` when it authors no op.
pub fn local(input: &Input, path: &sdf::Path) -> Result<Option<M4>> {
    let prim = input.stage.prim(path.clone());
    let p = path.as_str();
    let bad = |attr: &str, reason: String| Error::attribute(&input.file, p, attr, reason);
    let order =
        crate::input::read::static_value(&prim.attribute("xformOpOrder")).map_err(|e| bad("xformOpOrder", e))?;
    let ops: Vec<String> = match order {
        Some(Value::TokenVec(v)) => v.into_iter().map(|t| t.as_str().to_owned()).collect(),
        _ => return Ok(None),
    };
    if ops.is_empty() {
        return Ok(None);
    }
    let mut m = IDENTITY;
    for op in &ops {
        if op == "!resetXformStack!" {
            return Err(bad("xformOpOrder", "!resetXformStack! under a SkelRoot is not supported".into()));
        }
        let (invert, name) = match op.strip_prefix("!invert!") {
            Some(n) => (true, n),
            None => (false, op.as_str()),
        };
        let attr = prim.attribute(name);
        if attr.num_time_samples().map_err(|e| input.attr_err(p, name, &e))? > 1 {
            return Err(bad(
                name,
                "is animated: a skinned mesh or its skeleton transformed over time below their common ancestor is \
                 not supported (move the animation above both, e.g. onto the SkelRoot)"
                    .into(),
            ));
        }
        let value = crate::input::read::static_value(&attr)
            .map_err(|e| bad(name, e))?
            .ok_or_else(|| bad(name, "is listed in xformOpOrder but has no value".into()))?;
        let kind = name.strip_prefix("xformOp:").unwrap_or(name);
        let kind = kind.split(':').next().unwrap_or(kind);
        let mut op_m = op_matrix(kind, &value).ok_or_else(|| {
            bad(name, format!("unsupported op or value type {} for {kind}", crate::input::read::type_of(&value)))
        })?;
        if invert {
            op_m = inverse(&op_m).ok_or_else(|| bad(name, "!invert! of a singular op".into()))?;
        }
        // The op listed later applies to points first: M = op · M.
        m = mul(&op_m, &m);
    }
    Ok(Some(m))
}

fn vec3(value: &Value) -> Option<[f64; 3]> {
    match value {
        Value::Vec3d(v) => Some([v.x, v.y, v.z]),
        Value::Vec3f(v) => Some([v.x.into(), v.y.into(), v.z.into()]),
        Value::Vec3h(v) => Some([v.x.to_f64(), v.y.to_f64(), v.z.to_f64()]),
        _ => None,
    }
}

fn scalar(value: &Value) -> Option<f64> {
    match value {
        Value::Double(d) => Some(*d),
        Value::Float(f) => Some((*f).into()),
        Value::Half(h) => Some(h.to_f64()),
        _ => None,
    }
}

/// A rotation about axis `k` (0: x) by `deg` degrees, row-vector convention.
fn rotate(k: usize, deg: f64) -> M4 {
    let (s, c) = deg.to_radians().sin_cos();
    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
    let mut m = IDENTITY;
    m[i * 4 + i] = c;
    m[i * 4 + j] = s;
    m[j * 4 + i] = -s;
    m[j * 4 + j] = c;
    m
}

fn op_matrix(kind: &str, value: &Value) -> Option<M4> {
    let mut m = IDENTITY;
    match kind {
        "translate" => {
            let t = vec3(value)?;
            m[12..15].copy_from_slice(&t);
        }
        "scale" => {
            let s = vec3(value)?;
            (0..3).for_each(|k| m[k * 5] = s[k]);
        }
        "rotateX" => m = rotate(0, scalar(value)?),
        "rotateY" => m = rotate(1, scalar(value)?),
        "rotateZ" => m = rotate(2, scalar(value)?),
        "orient" => {
            let (w, x, y, z) = match value {
                Value::Quatd(q) => (q.w, q.x, q.y, q.z),
                Value::Quatf(q) => (q.w.into(), q.x.into(), q.y.into(), q.z.into()),
                _ => return None,
            };
            let n = (w * w + x * x + y * y + z * z).sqrt();
            let (w, x, y, z) = (w / n, x / n, y / n, z / n);
            m = [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y + z * w),
                2.0 * (z * x - y * w),
                0.0,
                2.0 * (x * y - z * w),
                1.0 - 2.0 * (z * z + x * x),
                2.0 * (y * z + x * w),
                0.0,
                2.0 * (z * x + y * w),
                2.0 * (y * z - x * w),
                1.0 - 2.0 * (y * y + x * x),
                0.0,
                0.0,
                0.0,
                0.0,
                1.0,
            ];
        }
        "transform" => match value {
            Value::Matrix4d(t) => m = t.0,
            _ => return None,
        },
        k if k.len() == 9 && k.starts_with("rotate") => {
            let angles = vec3(value)?;
            // rotateXYZ: X applies first, then Y, then Z (row vectors: Rx · Ry · Rz).
            for axis in k[6..].chars() {
                let a = match axis {
                    'X' => 0,
                    'Y' => 1,
                    'Z' => 2,
                    _ => return None,
                };
                m = mul(&m, &rotate(a, angles[a]));
            }
        }
        _ => return None,
    }
    Some(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn apply(m: &M4, p: [f64; 3]) -> [f64; 3] {
        let mut out = [0.0; 3];
        for (k, o) in out.iter_mut().enumerate() {
            *o = p[0] * m[k] + p[1] * m[4 + k] + p[2] * m[8 + k] + m[12 + k];
        }
        out
    }

    #[test]
    fn rotations_turn_points_counter_clockwise() {
        let p = apply(&rotate(2, 90.0), [1.0, 0.0, 0.0]);
        assert!((p[0]).abs() < 1e-12 && (p[1] - 1.0).abs() < 1e-12, "{p:?}");
        let xyz = op_matrix("rotateXYZ", &Value::Vec3d(openusd::gf::vec3d(90.0, 0.0, 90.0))).unwrap();
        // X first: y -> z; then Z: z stays.
        let p = apply(&xyz, [0.0, 1.0, 0.0]);
        assert!((p[2] - 1.0).abs() < 1e-12, "{p:?}");
    }
}
