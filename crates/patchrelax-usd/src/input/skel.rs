//! UsdSkel input: the posed points of a Mesh bound to a skeleton, computed as UsdSkel specifies, at each stage time
//! of the skeleton's animation.
//!
//! A mesh is **skinned** when it applies `SkelBindingAPI`, lies under a `SkelRoot` and resolves a `skel:skeleton`
//! (authored on it or inherited: the nearest prim at or above it that authors the relationship decides, so an
//! explicit empty `rel skel:skeleton = None` unbinds it, as in Pixar's `UsdSkelCache`). Its `points` are the bind
//! pose; the pose at time `t` is, as in Pixar's `UsdSkelBakeSkinning`:
//!
//! 1. the animation (`skel:animationSource`, resolved on the Skeleton or inherited from its ancestors) gives each
//!    of its joints a local transform `scale · rotate · translate` (`translations`, `rotations`, `scales` at `t`);
//!    they are mapped by name into the Skeleton's joint order, joints it does not animate keep `restTransforms`;
//! 2. joints are concatenated down the hierarchy (`joints` paths) into skeleton space, and each skinning transform
//!    is `inverse(bindTransform) · skelSpaceTransform`, mapped by name into the mesh's `skel:joints` order when it
//!    authors one (joints missing there: identity);
//! 3. the blend shapes (`skel:blendShapes` / `skel:blendShapeTargets`, weights from the animation's
//!    `blendShapeWeights` mapped by name) add `weight · offsets` to the bind points (sparse `pointIndices` too;
//!    with inbetweens, piecewise linear between them, the zero shape at 0 and the offsets at 1);
//! 4. linear blend skinning: `p = Σ wᵢ · skinᵢ(geomBindTransform(p))` over the `elementSize` influences of each
//!    vertex (`constant` interpolation: the one set of influences for every vertex, a rigid deformation).
//!
//! The arithmetic follows Pixar's (`UsdSkelMakeTransform` with a float rotation matrix, double matrices, float
//! points), so the poses equal `UsdSkel.BakeSkinning`'s (checked by `tests/python/test_skel.py`). The stage times
//! are the animation's samples (layer offsets applied); an animation without samples gives one pose at the default.
//!
//! Weights of a vertex that do not sum to 1 are normalised as `UsdSkelNormalizeWeights` does (a vertex whose
//! weights sum below float epsilon gets zero weights); the count is reported. Pixar's `BakeSkinning` itself skins
//! with the weights as authored.
//!
//! Refused, naming the prim and the attribute: dual-quaternion skinning (`primvars:skel:skinningMethod =
//! "dualQuaternion"`: openusd 0.6.0 has no DQS), joint indices outside the joints, influence arrays that do not fit
//! `elementSize × points`, a missing or untyped animation, animation arrays of the wrong length, a joint hierarchy
//! whose parents do not precede their children, inbetweens without a weight, time-sampled bind points, and a mesh
//! or skeleton with an animated transform below their common ancestor. Skinned points are in skeleton space; like
//! `BakeSkinning`, they are moved into the mesh's space through the static transforms between the two
//! ([`crate::input::xform`]).
//!
//! Besides the poses, each skinned mesh carries its **rigid prior** ([`Skinned::rigid_prior`]): per vertex, the
//! largest of its normalised joint weights (after merging repeated joints) — 1 where a vertex follows one joint
//! rigidly, lower in blend zones (0.5 halfway between two joints).

use crate::error::{Error, Result, Time};
use crate::input::read::Input;
use openusd::schemas::skel::{self, BlendShape, SkelAnimation, SkelBindingAPI, Skeleton, SkinningMethod};
use openusd::sdf::{self, Value};
use openusd::usd;
use std::collections::HashMap;

/// The relationship binding a skinned prim to its skeleton (blocked on the relaxed meshes of the output layer).
pub const SKELETON_REL: &str = "skel:skeleton";

use crate::input::xform::{IDENTITY, M4, mul};

/// The skinning of one mesh, read once; [`Skinned::pose`] computes its points at a stage time.
#[derive(Debug, Clone)]
pub struct Skinned {
    /// The enclosing `SkelRoot`.
    pub skel_root: String,
    /// The bound `Skeleton`.
    pub skeleton: String,
    /// The `SkelAnimation` that poses it.
    pub animation: String,
    /// The animation's sample times (stage times, ascending); `None`: it has none, one pose at the default.
    pub times: Option<Vec<f64>>,
    /// Per vertex: its largest normalised joint weight (1: rigid, lower in blend zones).
    pub rigid_prior: Vec<f64>,
    /// Vertices whose weights did not sum to 1 and were normalised.
    pub normalised: usize,
    /// The bind points (the mesh's `points`).
    pub bind: Vec<[f32; 3]>,
    parents: Vec<Option<usize>>,
    inverse_bind: Vec<M4>,
    rest: Vec<M4>,
    /// Per skeleton joint, its index in the animation's joint order.
    anim_joint: Vec<Option<usize>>,
    anim_joint_count: usize,
    /// Per binding joint (`skel:joints`, else the skeleton's), its skeleton index.
    mesh_joint: Vec<Option<usize>>,
    indices: Vec<i32>,
    weights: Vec<f32>,
    influences: usize,
    rigid: bool,
    geom_bind: M4,
    shapes: Vec<Shape>,
    anim_shape_count: usize,
    /// From skeleton space into the mesh's space (`None`: the same space).
    to_mesh: Option<M4>,
}

/// The animation's attribute queries for one run of [`Skinned::poses`] (not `Sync`: never kept in [`Skinned`]).
struct Queries {
    translations: usd::AttributeQuery,
    rotations: usd::AttributeQuery,
    scales: usd::AttributeQuery,
    weights: Option<usd::AttributeQuery>,
}

#[derive(Debug, Clone)]
struct Shape {
    /// Index of its weight in the animation's `blendShapes` order.
    weight: Option<usize>,
    offsets: Vec<[f32; 3]>,
    /// Sparse: the vertex of each offset; `None`: dense.
    points: Option<Vec<usize>>,
    /// Inbetween shapes: (weight, offsets in the layout of `offsets`), by ascending weight.
    inbetweens: Vec<(f32, Vec<[f32; 3]>)>,
}

impl Shape {
    /// The sub-shapes to add at weight `w` with their weights (`None`: the primary `offsets`, else an inbetween), as
    /// `UsdSkelBlendShapeQuery` resolves them: piecewise linear between the breakpoints — the inbetweens, the
    /// zero shape at 0 and the primary at 1 — extrapolated from the first or last segment outside them.
    fn sub_shapes(&self, w: f32) -> Vec<(Option<usize>, f32)> {
        if self.inbetweens.is_empty() {
            return vec![(None, w)];
        }
        // Breakpoints: (weight, sub-shape) with the zero shape as Some(usize::MAX).
        let mut points: Vec<(f32, Option<usize>)> =
            self.inbetweens.iter().enumerate().map(|(i, b)| (b.0, Some(i))).collect();
        points.push((0.0, Some(usize::MAX)));
        points.push((1.0, None));
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let last = points.len() - 2;
        let k = points.windows(2).position(|s| w < s[1].0).unwrap_or(last).min(last);
        let ((w0, s0), (w1, s1)) = (points[k], points[k + 1]);
        let t = (w - w0) / (w1 - w0);
        [(s0, 1.0 - t), (s1, t)].into_iter().filter(|(s, _)| *s != Some(usize::MAX)).collect()
    }
}

/// Whether the mesh applies `SkelBindingAPI` (the condition for UsdSkel to skin it).
fn applies_binding(input: &Input, prim: &usd::Prim) -> Result<bool> {
    let path = prim.path().as_str();
    let api = prim.api_schemas().map_err(|e| input.prim_err(path, &e))?;
    Ok(api.iter().any(|t| t.as_str() == "SkelBindingAPI"))
}

/// The nearest `SkelRoot` at or above `path`.
fn skel_root(input: &Input, path: &sdf::Path) -> Result<Option<sdf::Path>> {
    for p in path.ancestors_below_root() {
        if input.type_name(&input.stage.prim(p.clone()))? == "SkelRoot" {
            return Ok(Some(p));
        }
    }
    Ok(None)
}

/// The target of `rel` resolved by inheritance: the nearest prim at or above `path` that authors an opinion
/// decides (an explicit empty list unbinds); `Ok(None)` when none does or the decisive list is empty.
fn inherited(input: &Input, path: &sdf::Path, rel: &str) -> Result<Option<(sdf::Path, sdf::Path)>> {
    for p in path.ancestors_below_root() {
        let r = input.stage.prim(p.clone()).relationship(rel);
        if r.has_authored_targets().map_err(|e| input.attr_err(p.as_str(), rel, &e))? {
            let targets = r.targets().map_err(|e| input.attr_err(p.as_str(), rel, &e))?;
            return Ok(targets.into_iter().next().map(|t| (p, t)));
        }
    }
    Ok(None)
}

/// Whether `path` is skinned (see the module doc), without reading the skinning.
pub fn is_skinned(input: &Input, prim: &usd::Prim) -> Result<bool> {
    Ok(applies_binding(input, prim)?
        && skel_root(input, prim.path())?.is_some()
        && inherited(input, prim.path(), "skel:skeleton")?.is_some()
        && has_influences(input, prim)?)
}

/// Whether the mesh authors joint influences or blend shapes (else UsdSkel has nothing to apply).
fn has_influences(input: &Input, prim: &usd::Prim) -> Result<bool> {
    let path = prim.path().as_str();
    for name in ["primvars:skel:jointIndices", "skel:blendShapeTargets"] {
        let authored = if name.starts_with("primvars") {
            prim.attribute(name).type_name().map_err(|e| input.attr_err(path, name, &e))?.is_some()
        } else {
            prim.relationship(name).has_authored_targets().map_err(|e| input.attr_err(path, name, &e))?
        };
        if authored {
            return Ok(true);
        }
    }
    Ok(false)
}

/// The skeleton, animation and stage times of a skinned mesh, for `patchrelax info`.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub skel_root: String,
    pub skeleton: String,
    pub animation: Option<String>,
    pub times: Vec<f64>,
}

impl Skinned {
    /// The skinning of the Mesh `prim`, or `None` when UsdSkel does not skin it.
    pub fn read(input: &Input, prim: &usd::Prim) -> Result<Option<Skinned>> {
        if !is_skinned(input, prim)? {
            return Ok(None);
        }
        read_skinned(input, prim).map(Some)
    }

    /// The bind pose in the space of the posed points (skeleton space): the mesh's `points` through its
    /// `geomBindTransform` — the rest of a skinned mesh, so that a bind transform that scales or turns the mesh does
    /// not make every pose look stretched against it.
    pub fn bind_pose(&self) -> Vec<[f32; 3]> {
        if self.influences == 0 {
            return self.bind.clone(); // blend shapes only: not skinned, the points stay in the mesh's space
        }
        let mut points: Vec<[f32; 3]> = self.bind.iter().map(|p| transform_f(&self.geom_bind, p)).collect();
        self.place_in_mesh_space(&mut points);
        points
    }

    /// Skeleton-space points into the mesh's space, where the output is authored (as `UsdSkel.BakeSkinning` does).
    fn place_in_mesh_space(&self, points: &mut [[f32; 3]]) {
        if let Some(m) = &self.to_mesh {
            points.iter_mut().for_each(|p| *p = transform_f(m, p));
        }
    }

    /// The posed points at stage time `time` (`None`: the default).
    pub fn pose(&self, input: &Input, time: Option<f64>) -> Result<Vec<[f32; 3]>> {
        Ok(self.poses(input, time.as_ref().map(std::slice::from_ref))?.swap_remove(0))
    }

    /// The posed points at each of `times` (`None`: one pose at the default). The animation's attributes are read
    /// through one query each (openusd decodes a whole sample map per plain timed read).
    pub fn poses(&self, input: &Input, times: Option<&[f64]>) -> Result<Vec<Vec<[f32; 3]>>> {
        let prim = input.stage.prim(self.animation.as_str());
        let weights = prim.attribute("blendShapeWeights");
        let has_weights =
            weights.type_name().map_err(|e| input.attr_err(&self.animation, "blendShapeWeights", &e))?.is_some();
        let queries = Queries {
            translations: prim.attribute("translations").query(),
            rotations: prim.attribute("rotations").query(),
            scales: prim.attribute("scales").query(),
            weights: has_weights.then(|| weights.query()),
        };
        match times {
            None => Ok(vec![self.pose_with(input, &queries, None)?]),
            Some(ts) => ts.iter().map(|&t| self.pose_with(input, &queries, Some(t))).collect(),
        }
    }

    fn pose_with(&self, input: &Input, queries: &Queries, time: Option<f64>) -> Result<Vec<[f32; 3]>> {
        let local = self.local_transforms(input, queries, time)?;
        // Skeleton space: local · parent's skeleton-space transform (parents precede children).
        let mut skel: Vec<M4> = Vec::with_capacity(local.len());
        for (i, m) in local.iter().enumerate() {
            let s = match self.parents[i] {
                Some(p) => mul(m, &skel[p]),
                None => *m,
            };
            skel.push(s);
        }
        let skinning: Vec<M4> = skel.iter().zip(&self.inverse_bind).map(|(s, b)| mul(b, s)).collect();
        let mesh: Vec<M4> = self.mesh_joint.iter().map(|j| j.map_or(IDENTITY, |j| skinning[j])).collect();
        let mut points = self.bind.clone();
        if !self.shapes.is_empty() {
            let weights = self.shape_weights(input, queries, time)?;
            for s in &self.shapes {
                let w = s.weight.map_or(0.0, |k| weights[k]);
                if w == 0.0 {
                    continue;
                }
                for (sub, w) in s.sub_shapes(w) {
                    if w == 0.0 {
                        continue;
                    }
                    let offsets = match sub {
                        None => &s.offsets,
                        Some(i) => &s.inbetweens[i].1,
                    };
                    let add = |p: &mut [f32; 3], o: &[f32; 3]| (0..3).for_each(|k| p[k] += o[k] * w);
                    match &s.points {
                        Some(ix) => ix.iter().zip(offsets).for_each(|(&v, o)| add(&mut points[v], o)),
                        None => points.iter_mut().zip(offsets).for_each(|(p, o)| add(p, o)),
                    }
                }
            }
        }
        let n = self.influences;
        if n == 0 {
            return Ok(points);
        }
        self.skin(&mesh, &mut points);
        self.place_in_mesh_space(&mut points);
        Ok(points)
    }

    /// Linear blend skinning of `points` in place with the mesh-order skinning transforms.
    fn skin(&self, mesh: &[M4], points: &mut [[f32; 3]]) {
        let n = self.influences;
        for (v, p) in points.iter_mut().enumerate() {
            let at = transform_f(&self.geom_bind, p);
            let mut acc = [0.0f32; 3];
            let base = if self.rigid { 0 } else { v * n };
            for slot in base..base + n {
                let w = self.weights[slot];
                if w != 0.0 {
                    let q = transform_f(&mesh[self.indices[slot] as usize], &at);
                    (0..3).for_each(|k| acc[k] += q[k] * w);
                }
            }
            *p = acc;
        }
    }

    /// Joint-local transforms in the skeleton's order at `time`.
    fn local_transforms(&self, input: &Input, queries: &Queries, time: Option<f64>) -> Result<Vec<M4>> {
        let mut out = self.rest.clone();
        if self.anim_joint_count == 0 {
            return Ok(out);
        }
        let n = self.anim_joint_count;
        let t = self.read_array(input, &queries.translations, "translations", time, n, vec3s)?;
        let r = self.read_array(input, &queries.rotations, "rotations", time, n, quats)?;
        let s = self.read_array(input, &queries.scales, "scales", time, n, vec3s)?;
        out.resize(self.parents.len(), IDENTITY);
        for (j, slot) in self.anim_joint.iter().enumerate() {
            if let Some(k) = *slot {
                out[j] = make_transform(t[k], r[k], s[k]);
            }
        }
        Ok(out)
    }

    /// Blend shape weights in the animation's `blendShapes` order at `time` (unauthored: zeros).
    fn shape_weights(&self, input: &Input, queries: &Queries, time: Option<f64>) -> Result<Vec<f32>> {
        let Some(query) = &queries.weights else { return Ok(vec![0.0; self.anim_shape_count]) };
        self.read_array(input, query, "blendShapeWeights", time, self.anim_shape_count, |v| {
            crate::input::read::scalar_array(v).map(|a| a.into_iter().map(|x| x as f32).collect())
        })
    }

    fn read_array<T>(
        &self,
        input: &Input,
        query: &usd::AttributeQuery,
        name: &str,
        time: Option<f64>,
        n: usize,
        decode: impl Fn(&Value) -> Option<Vec<T>>,
    ) -> Result<Vec<T>> {
        let anim = self.animation.as_str();
        let what = if name == "blendShapeWeights" { "blend shapes" } else { "joints" };
        let value = query
            .get_at::<Value>(time.map(usd::TimeCode::new))
            .map_err(|e| input.attr_err(anim, name, &e))?
            .filter(|v| !v.is_value_block())
            .ok_or_else(|| {
                Error::attribute(
                    &input.file,
                    anim,
                    name,
                    format!("has no value at {} (the animation has {n} {what})", Time(time)),
                )
            })?;
        let values = decode(&value).ok_or_else(|| {
            Error::attribute(
                &input.file,
                anim,
                name,
                format!("unexpected type {}", crate::input::read::type_of(&value)),
            )
        })?;
        if values.len() != n {
            return Err(Error::attribute(
                &input.file,
                anim,
                name,
                format!("has {} values at {} but the animation has {n} {what}", values.len(), Time(time)),
            ));
        }
        Ok(values)
    }
}

/// Where the skeleton, animation and times of a skinned mesh come from, for `patchrelax info` (no validation of
/// the skinning itself).
pub fn summary(input: &Input, prim: &usd::Prim) -> Result<Option<Summary>> {
    if !is_skinned(input, prim)? {
        return Ok(None);
    }
    let path = prim.path();
    let root = skel_root(input, path)?.map(|p| p.as_str().to_owned()).unwrap_or_default();
    let (_, skeleton) = inherited(input, path, "skel:skeleton")?.unwrap_or((path.clone(), path.clone()));
    let animation = inherited(input, &skeleton, "skel:animationSource")?.map(|(_, a)| a);
    let times = match &animation {
        Some(a) => animation_times(input, &input.stage.prim(a.clone()))?,
        None => Vec::new(),
    };
    Ok(Some(Summary {
        skel_root: root,
        skeleton: skeleton.as_str().to_owned(),
        animation: animation.map(|a| a.as_str().to_owned()),
        times,
    }))
}

/// The `skel:animationSource` of the Skeleton at `skeleton` (authored on it or inherited).
pub fn animation_source(input: &Input, skeleton: &sdf::Path) -> Result<Option<String>> {
    Ok(inherited(input, skeleton, "skel:animationSource")?.map(|(_, a)| a.as_str().to_owned()))
}

/// The union of the sample times of the animation's attributes (stage times).
pub fn animation_times(input: &Input, anim: &usd::Prim) -> Result<Vec<f64>> {
    let mut times = Vec::new();
    for name in ["translations", "rotations", "scales", "blendShapeWeights"] {
        times.extend(input.sample_times(anim, name)?);
    }
    times.sort_by(f64::total_cmp);
    times.dedup();
    Ok(times)
}

fn read_skinned(input: &Input, prim: &usd::Prim) -> Result<Skinned> {
    let file = input.file.as_str();
    let path = prim.path().as_str();
    let root = skel_root(input, prim.path())?.expect("checked by is_skinned");
    let (_, skel_path) = inherited(input, prim.path(), "skel:skeleton")?.expect("checked by is_skinned");
    let skel_name = skel_path.as_str().to_owned();
    let bad = |attr: &str, reason: String| Error::attribute(file, path, attr, reason);
    let ctx = |p: &str, e: Box<dyn std::fmt::Display>| input.prim_err(p, &e);

    let binding = SkelBindingAPI::get(&input.stage, prim.path().clone()).map_err(|e| ctx(path, Box::new(e)))?;
    let binding = binding.ok_or_else(|| Error::prim(file, path, "SkelBindingAPI is listed but cannot be read"))?;
    if binding.skinning_method().map_err(|e| ctx(path, Box::new(e)))? == SkinningMethod::DualQuaternion {
        return Err(bad(
            "primvars:skel:skinningMethod",
            "dual-quaternion skinning is not supported (openusd 0.6.0, patchrelax's reader, has only linear blend \
             skinning); author \"classicLinear\" or bake the skinning first (UsdSkel.BakeSkinning)"
                .into(),
        ));
    }

    // The skeleton.
    let skeleton = Skeleton::get(&input.stage, skel_path.clone()).map_err(|e| ctx(&skel_name, Box::new(e)))?;
    let skeleton = skeleton.ok_or_else(|| {
        bad("skel:skeleton", format!("targets {skel_name}, which is not a Skeleton (or does not exist)"))
    })?;
    let joints = skeleton.joints().map_err(|e| ctx(&skel_name, Box::new(e)))?;
    if joints.is_empty() {
        return Err(Error::attribute(file, &skel_name, "joints", "has no joints"));
    }
    let topology = skel::Topology::from_joint_paths(&joints);
    topology.validate().map_err(|e| {
        Error::attribute(file, &skel_name, "joints", format!("{e} (parents must precede their children)"))
    })?;
    let parents: Vec<Option<usize>> = topology.parents().iter().map(|&p| usize::try_from(p).ok()).collect();
    let bind = skeleton.bind_transforms().map_err(|e| ctx(&skel_name, Box::new(e)))?;
    if bind.len() != joints.len() {
        return Err(Error::attribute(
            file,
            &skel_name,
            "bindTransforms",
            format!("has {} matrices for {} joints", bind.len(), joints.len()),
        ));
    }
    let inverse_bind = bind.iter().map(|m| m.inverse().map_or(IDENTITY, |i| i.0)).collect();
    let rest: Vec<M4> =
        skeleton.rest_transforms().map_err(|e| ctx(&skel_name, Box::new(e)))?.iter().map(|m| m.0).collect();
    let to_mesh = crate::input::xform::between(input, &skel_path, prim.path())?;

    // The animation.
    let Some((anim_at, anim_path)) = inherited(input, &skel_path, "skel:animationSource")? else {
        return Err(Error::attribute(
            file,
            &skel_name,
            "skel:animationSource",
            "is not authored on the skeleton or an ancestor: no SkelAnimation poses it, so the mesh would only \
             show its bind pose",
        ));
    };
    let anim_name = anim_path.as_str().to_owned();
    let anim = SkelAnimation::get(&input.stage, anim_path.clone()).map_err(|e| ctx(&anim_name, Box::new(e)))?;
    let anim = anim.ok_or_else(|| {
        Error::attribute(
            file,
            anim_at.as_str(),
            "skel:animationSource",
            format!("targets {anim_name}, which is not a SkelAnimation (or does not exist)"),
        )
    })?;
    let anim_prim = input.stage.prim(anim_path.clone());
    let anim_joints = anim.joints().map_err(|e| ctx(&anim_name, Box::new(e)))?;
    let anim_shapes = anim.blend_shapes().map_err(|e| ctx(&anim_name, Box::new(e)))?;
    let by_name = |names: &[String]| -> HashMap<String, usize> {
        names.iter().enumerate().map(|(i, n)| (n.clone(), i)).collect()
    };
    let anim_index = by_name(&anim_joints);
    let anim_joint: Vec<Option<usize>> = joints.iter().map(|j| anim_index.get(j).copied()).collect();
    if !anim_joints.is_empty() {
        for name in ["translations", "rotations", "scales"] {
            if anim_prim.attribute(name).type_name().map_err(|e| input.attr_err(&anim_name, name, &e))?.is_none() {
                return Err(Error::attribute(
                    file,
                    &anim_name,
                    name,
                    format!(
                        "is not authored: UsdSkel needs translations, rotations and scales for its {} joints",
                        anim_joints.len()
                    ),
                ));
            }
        }
    }
    if (anim_joints.is_empty() || anim_joint.contains(&None)) && rest.len() != joints.len() {
        let animated = anim_joint.iter().filter(|j| j.is_some()).count();
        return Err(Error::attribute(
            file,
            &skel_name,
            "restTransforms",
            format!(
                "has {} matrices for {} joints, and the animation {anim_name} poses only {animated} of them (the \
                 others keep their rest transforms)",
                rest.len(),
                joints.len()
            ),
        ));
    }
    let times = animation_times(input, &anim_prim)?;

    // The binding.
    let subset = binding.joint_subset().map_err(|e| ctx(path, Box::new(e)))?;
    let skel_index = by_name(&joints);
    let mesh_joint: Vec<Option<usize>> = if subset.is_empty() {
        (0..joints.len()).map(Some).collect()
    } else {
        subset.iter().map(|j| skel_index.get(j).copied()).collect()
    };
    let bind_points = read_bind(input, prim)?;
    let point_count = bind_points.len();
    let indices_attr = prim.attribute("primvars:skel:jointIndices");
    let interpolation = binding.interpolation().map_err(|e| ctx(path, Box::new(e)))?;
    let rigid = interpolation == skel::InfluenceInterpolation::Constant;
    let element = binding.elements_per_element().map_err(|e| ctx(path, Box::new(e)))?;
    let (indices, weights) = if indices_attr.type_name().map_err(|e| ctx(path, Box::new(e)))?.is_some() {
        let indices = binding.joint_indices().map_err(|e| ctx(path, Box::new(e)))?;
        (indices, binding.joint_weights().map_err(|e| ctx(path, Box::new(e)))?)
    } else {
        (Vec::new(), Vec::new())
    };
    let influences;
    let (indices, mut weights) = if indices.is_empty() && weights.is_empty() {
        // Blend shapes only: no joint influences, so no skinning (influences 0), as in UsdSkel.
        influences = 0;
        (Vec::new(), Vec::new())
    } else {
        if element < 1 {
            return Err(bad("primvars:skel:jointIndices", format!("elementSize {element} must be at least 1")));
        }
        influences = element as usize;
        let expected = if rigid { influences } else { influences * point_count };
        if indices.len() != expected {
            let why = if rigid {
                format!("constant interpolation needs elementSize ({influences}) values")
            } else {
                format!("elementSize {influences} × {point_count} points needs {expected}")
            };
            return Err(bad("primvars:skel:jointIndices", format!("has {} values: {why}", indices.len())));
        }
        if weights.len() != indices.len() {
            return Err(bad(
                "primvars:skel:jointWeights",
                format!("has {} values but primvars:skel:jointIndices has {}", weights.len(), indices.len()),
            ));
        }
        (indices, weights)
    };
    let joint_count = mesh_joint.len();
    let order = if subset.is_empty() {
        format!("the {joint_count} joints of {skel_name}")
    } else {
        format!("the {joint_count} joints of {path}.skel:joints")
    };
    for (slot, (&j, &w)) in indices.iter().zip(&weights).enumerate() {
        let vertex = if rigid { String::new() } else { format!(" (vertex {})", slot / influences) };
        if j < 0 || j as usize >= joint_count {
            return Err(bad("primvars:skel:jointIndices", format!("[{slot}] = {j}{vertex} is outside {order}")));
        }
        if !w.is_finite() {
            return Err(bad("primvars:skel:jointWeights", format!("[{slot}] = {w}{vertex} is not finite")));
        }
    }
    let normalised = normalize_weights(&mut weights, influences.max(1));
    let rigid_prior = match influences {
        0 => vec![1.0; point_count],
        n => rigid_prior(&indices, &weights, n, if rigid { 0 } else { point_count }, point_count),
    };
    let geom_bind = binding.geom_bind_transform().map_err(|e| ctx(path, Box::new(e)))?.map_or(IDENTITY, |m| m.0);

    // Blend shapes.
    let shape_names = binding.blend_shapes().map_err(|e| ctx(path, Box::new(e)))?;
    let targets = binding.blend_shape_targets().map_err(|e| ctx(path, Box::new(e)))?;
    if shape_names.len() != targets.len() {
        return Err(bad(
            "skel:blendShapeTargets",
            format!("has {} targets but skel:blendShapes names {}", targets.len(), shape_names.len()),
        ));
    }
    let anim_shape_index = by_name(&anim_shapes);
    let mut shapes = Vec::with_capacity(targets.len());
    for (name, target) in shape_names.iter().zip(&targets) {
        let tname = target.as_str();
        let shape = BlendShape::get(&input.stage, target.clone()).map_err(|e| ctx(tname, Box::new(e)))?;
        let shape = shape.ok_or_else(|| {
            bad("skel:blendShapeTargets", format!("targets {tname}, which is not a BlendShape (or does not exist)"))
        })?;
        let offsets: Vec<[f32; 3]> =
            shape.offsets().map_err(|e| ctx(tname, Box::new(e)))?.into_iter().map(|v| [v.x, v.y, v.z]).collect();
        let point_indices = shape.point_indices().map_err(|e| ctx(tname, Box::new(e)))?;
        let points = if point_indices.is_empty() {
            if offsets.len() != point_count {
                return Err(Error::attribute(
                    file,
                    tname,
                    "offsets",
                    format!(
                        "has {} offsets for the {point_count} points of {path} (and no pointIndices)",
                        offsets.len()
                    ),
                ));
            }
            None
        } else {
            if point_indices.len() != offsets.len() {
                return Err(Error::attribute(
                    file,
                    tname,
                    "pointIndices",
                    format!("has {} entries but offsets has {}", point_indices.len(), offsets.len()),
                ));
            }
            let mut ix = Vec::with_capacity(point_indices.len());
            for (k, &v) in point_indices.iter().enumerate() {
                match usize::try_from(v).ok().filter(|&v| v < point_count) {
                    Some(v) => ix.push(v),
                    None => {
                        return Err(Error::attribute(
                            file,
                            tname,
                            "pointIndices",
                            format!("[{k}] = {v} is outside the {point_count} points of {path}"),
                        ));
                    }
                }
            }
            Some(ix)
        };
        let mut inbetweens = Vec::new();
        for b in shape.inbetweens().map_err(|e| ctx(tname, Box::new(e)))? {
            let attr = format!("inbetweens:{}", b.name);
            let w = b.weight.ok_or_else(|| {
                Error::attribute(file, tname, &attr, "has no weight metadata (UsdSkel needs it to place the shape)")
            })?;
            if !w.is_finite() || w == 0.0 || w == 1.0 {
                return Err(Error::attribute(
                    file,
                    tname,
                    &attr,
                    format!("weight {w}: an inbetween needs a finite weight other than 0 (the rest) and 1 (offsets)"),
                ));
            }
            if b.offsets.len() != offsets.len() {
                return Err(Error::attribute(
                    file,
                    tname,
                    &attr,
                    format!("has {} offsets but the shape's offsets has {}", b.offsets.len(), offsets.len()),
                ));
            }
            inbetweens.push((w, b.offsets.into_iter().map(|v| [v.x, v.y, v.z]).collect()));
        }
        inbetweens.sort_by(|a: &(f32, Vec<[f32; 3]>), b| a.0.total_cmp(&b.0));
        shapes.push(Shape { weight: anim_shape_index.get(name).copied(), offsets, points, inbetweens });
    }

    Ok(Skinned {
        skel_root: root.as_str().to_owned(),
        skeleton: skel_name,
        animation: anim_name,
        times: (!times.is_empty()).then_some(times),
        rigid_prior,
        normalised,
        bind: bind_points,
        parents,
        inverse_bind,
        rest,
        anim_joint,
        anim_joint_count: anim_joints.len(),
        mesh_joint,
        indices,
        weights,
        influences,
        rigid,
        geom_bind,
        shapes,
        anim_shape_count: anim_shapes.len(),
        to_mesh,
    })
}

/// The mesh's `points` (the bind pose): its default, else its only sample; more samples are refused.
fn read_bind(input: &Input, prim: &usd::Prim) -> Result<Vec<[f32; 3]>> {
    let path = prim.path().as_str();
    let times = input.sample_times(prim, "points")?;
    if times.len() > 1 {
        return Err(Error::attribute(
            &input.file,
            path,
            "points",
            format!(
                "has {} time samples on a skinned mesh: UsdSkel would skin each of them, which is not supported; \
                 the bind pose must be one value",
                times.len()
            ),
        ));
    }
    let value = input.static_value(&prim.attribute("points"))?.ok_or_else(|| {
        Error::attribute(&input.file, path, "points", "has no value (the bind pose of the skinned mesh)")
    })?;
    crate::input::read::vec3_array(value).map_err(|found| {
        Error::attribute(&input.file, path, "points", format!("expected an array of 3-vectors, found {found}"))
    })
}

/// Normalise each run of `n` weights to sum 1, as `UsdSkelNormalizeWeights` does (a run summing below float
/// epsilon becomes zeros); runs already within 1e-6 of 1 are left as authored. Returns how many runs changed.
pub fn normalize_weights(weights: &mut [f32], n: usize) -> usize {
    let mut changed = 0;
    for run in weights.chunks_mut(n) {
        let sum: f32 = run.iter().sum();
        if (sum - 1.0).abs() <= 1e-6 {
            continue;
        }
        changed += 1;
        if sum > f32::EPSILON {
            run.iter_mut().for_each(|w| *w /= sum);
        } else {
            run.iter_mut().for_each(|w| *w = 0.0);
        }
    }
    changed
}

/// Per vertex, the largest total weight of one joint (repeated joints merged) among its normalised influences;
/// `varying` is the point count for per-vertex influences, 0 for one constant set shared by the `points` vertices.
fn rigid_prior(indices: &[i32], weights: &[f32], n: usize, varying: usize, points: usize) -> Vec<f64> {
    let one = |run: usize| -> f64 {
        let (ix, ws) = (&indices[run * n..run * n + n], &weights[run * n..run * n + n]);
        let total: f64 = ws.iter().map(|&w| f64::from(w)).sum();
        if total <= 0.0 {
            return 1.0; // no influence: the vertex does not move with any joint, it is as rigid as it gets
        }
        ix.iter()
            .map(|j| ix.iter().zip(ws).filter(|(k, _)| *k == j).map(|(_, &w)| f64::from(w)).sum::<f64>() / total)
            .fold(0.0, f64::max)
    };
    if varying == 0 { vec![one(0); points] } else { (0..varying).map(one).collect() }
}

/// A float point through an affine double matrix, as `GfMatrix4d::Transform(GfVec3f)` (double sums, float result).
fn transform_f(m: &M4, p: &[f32; 3]) -> [f32; 3] {
    let (x, y, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
    let mut out = [0.0f32; 3];
    for (k, o) in out.iter_mut().enumerate() {
        *o = (x * m[k] + y * m[4 + k] + z * m[8 + k] + m[12 + k]) as f32;
    }
    out
}

/// `UsdSkelMakeTransform`: `scale · rotate · translate`, the rotation as a float 3×3 matrix
/// (`GfMatrix3f(GfQuatf)`), scaled rows in float.
fn make_transform(t: [f32; 3], q: [f32; 4], s: [f32; 3]) -> M4 {
    let [r, i0, i1, i2] = q;
    let f = |v: f32| f64::from(v);
    let rot = [
        [
            (1.0 - 2.0 * f(i1 * i1 + i2 * i2)) as f32,
            (2.0 * f(i0 * i1 + i2 * r)) as f32,
            (2.0 * f(i2 * i0 - i1 * r)) as f32,
        ],
        [
            (2.0 * f(i0 * i1 - i2 * r)) as f32,
            (1.0 - 2.0 * f(i2 * i2 + i0 * i0)) as f32,
            (2.0 * f(i1 * i2 + i0 * r)) as f32,
        ],
        [
            (2.0 * f(i2 * i0 + i1 * r)) as f32,
            (2.0 * f(i1 * i2 - i0 * r)) as f32,
            (1.0 - 2.0 * f(i1 * i1 + i0 * i0)) as f32,
        ],
    ];
    let mut m = IDENTITY;
    for row in 0..3 {
        for col in 0..3 {
            m[row * 4 + col] = f64::from(rot[row][col] * s[row]);
        }
    }
    m[12] = f(t[0]);
    m[13] = f(t[1]);
    m[14] = f(t[2]);
    m
}

fn vec3s(v: &Value) -> Option<Vec<[f32; 3]>> {
    crate::input::read::vec3_array(v.clone()).ok()
}

/// Quaternions as `[real, i, j, k]` floats.
fn quats(v: &Value) -> Option<Vec<[f32; 4]>> {
    match v {
        Value::QuatfVec(q) => Some(q.iter().map(|q| [q.w, q.x, q.y, q.z]).collect()),
        Value::QuatdVec(q) => Some(q.iter().map(|q| [q.w as f32, q.x as f32, q.y as f32, q.z as f32]).collect()),
        Value::QuathVec(q) => {
            Some(q.iter().map(|q| [q.w.to_f32(), q.x.to_f32(), q.y.to_f32(), q.z.to_f32()]).collect())
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_normalise_like_usdskel() {
        let mut w = vec![0.5, 0.5, 0.0, 1.5, 0.5, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(normalize_weights(&mut w, 3), 2);
        assert_eq!(w, vec![0.5, 0.5, 0.0, 0.75, 0.25, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn rigid_prior_is_the_largest_joint_weight() {
        // One joint; half and half; joint 1 twice (merged: 0.8) against joint 0; padded; no weight at all.
        let indices = [0, 0, 0, 0, 1, 0, 1, 1, 0, 2, 0, 0, 1, 2, 0];
        let weights = [1.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.4, 0.4, 0.2, 0.7, 0.3, 0.0, 0.0, 0.0, 0.0];
        let prior = rigid_prior(&indices, &weights, 3, 5, 5);
        assert_eq!(prior[..2], [1.0, 0.5]);
        assert!((prior[2] - 0.8).abs() < 1e-6, "{}", prior[2]);
        assert!((prior[3] - 0.7).abs() < 1e-6, "{}", prior[3]);
        assert_eq!(prior[4], 1.0);
        assert_eq!(rigid_prior(&[0, 1], &[0.25, 0.75], 2, 0, 3), vec![0.75; 3]);
    }

    #[test]
    fn transforms_compose_scale_rotate_translate() {
        // 90° about z: x -> y; scale 2 in x first; then translate by (1, 0, 0).
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let m = make_transform([1.0, 0.0, 0.0], [h, 0.0, 0.0, h], [2.0, 1.0, 1.0]);
        let p = transform_f(&m, &[1.0, 0.0, 0.0]);
        assert!((p[0] - 1.0).abs() < 1e-6 && (p[1] - 2.0).abs() < 1e-6 && p[2].abs() < 1e-6, "{p:?}");
        assert_eq!(mul(&IDENTITY, &m), m);
    }
}
