//! A summary of a stage for `patchrelax info`: its layer metadata and every Mesh with its point and face
//! counts, the stage times of its `points` samples, and, for meshes applying `PatchRelaxAPI`, the settings a
//! relax run would use (schema fallbacks applied); the UsdSkel skeletons and animations, and for each skinned mesh
//! its skeleton, animation and the stage times it is posed at.

use crate::error::Result;
use crate::input::read::{self, Input, LayerMetadata};
use crate::schema::PrimSettings;
use std::path::Path;

/// The summary of one stage.
#[derive(Debug, Clone)]
pub struct StageInfo {
    pub file: String,
    pub metadata: LayerMetadata,
    pub meshes: Vec<MeshInfo>,
    /// Every `Skeleton` prim.
    pub skeletons: Vec<SkeletonInfo>,
    /// Every `SkelAnimation` prim.
    pub animations: Vec<AnimationInfo>,
}

/// One `Skeleton`.
#[derive(Debug, Clone)]
pub struct SkeletonInfo {
    pub path: String,
    pub joints: usize,
    /// Its `skel:animationSource` (authored on it or inherited).
    pub animation: Option<String>,
}

/// One `SkelAnimation`.
#[derive(Debug, Clone)]
pub struct AnimationInfo {
    pub path: String,
    pub joints: usize,
    pub blend_shapes: usize,
    /// Stage times of its samples.
    pub times: Vec<f64>,
}

/// One Mesh.
#[derive(Debug, Clone)]
pub struct MeshInfo {
    pub path: String,
    pub has_api: bool,
    /// Enclosing instance (the mesh cannot be relaxed in place).
    pub instance: Option<String>,
    /// Points at the default or first sample; `Err` holds the reason they could not be read.
    pub points: std::result::Result<usize, String>,
    pub faces: std::result::Result<usize, String>,
    /// Stage times of the `points` samples.
    pub times: Vec<f64>,
    /// Settings when the mesh applies `PatchRelaxAPI` (`Err`: why they are invalid).
    pub settings: Option<std::result::Result<PrimSettings, String>>,
    /// Why `relax` would refuse the rest these settings name (a rest prim of another topology or point count, a
    /// missing target, ...), checked as `relax` checks it; `None` when it is usable or there are no settings.
    pub rest_error: Option<String>,
    /// The advice of the rest's error, for the front end to spell.
    pub rest_advice: Option<crate::error::Advice>,
    /// For a mesh UsdSkel skins: its skeleton, animation and pose times (`Err`: why the binding cannot be read).
    pub skinned: Option<std::result::Result<crate::input::skel::Summary, String>>,
}

/// Summarise the stage at `path`.
pub fn info(path: &Path) -> Result<StageInfo> {
    crate::panics::contain(&path.display().to_string(), || info_contained(path))
}

fn info_contained(path: &Path) -> Result<StageInfo> {
    let input = read::open(path)?;
    let entries = input.meshes()?;
    input.check_composition()?;
    let mut meshes = Vec::with_capacity(entries.len());
    for e in entries {
        meshes.push(mesh_info(&input, e)?);
    }
    let (skeletons, animations) = skel_prims(&input)?;
    Ok(StageInfo { file: input.file.clone(), metadata: input.layer_metadata()?, meshes, skeletons, animations })
}

/// The stage's `Skeleton` and `SkelAnimation` prims.
fn skel_prims(input: &Input) -> Result<(Vec<SkeletonInfo>, Vec<AnimationInfo>)> {
    use openusd::schemas::skel::{SkelAnimation, Skeleton};
    let mut paths = Vec::new();
    input
        .stage
        .traverse(openusd::usd::PrimPredicate::DEFAULT, |p| paths.push(p.clone()))
        .map_err(|e| input.prim_err("/", &e))?;
    let (mut skeletons, mut animations) = (Vec::new(), Vec::new());
    for path in paths {
        let prim = input.stage.prim(path.clone());
        let p = path.as_str();
        match input.type_name(&prim)?.as_str() {
            "Skeleton" => {
                let joints = match Skeleton::get(&input.stage, path.clone()).map_err(|e| input.prim_err(p, &e))? {
                    Some(s) => s.joints().map_err(|e| input.prim_err(p, &e))?.len(),
                    None => 0,
                };
                let animation = crate::input::skel::animation_source(input, &path)?;
                skeletons.push(SkeletonInfo { path: p.to_owned(), joints, animation });
            }
            "SkelAnimation" => {
                let Some(a) = SkelAnimation::get(&input.stage, path.clone()).map_err(|e| input.prim_err(p, &e))? else {
                    continue;
                };
                animations.push(AnimationInfo {
                    path: p.to_owned(),
                    joints: a.joints().map_err(|e| input.prim_err(p, &e))?.len(),
                    blend_shapes: a.blend_shapes().map_err(|e| input.prim_err(p, &e))?.len(),
                    times: crate::input::skel::animation_times(input, &prim)?,
                });
            }
            _ => {}
        }
    }
    Ok((skeletons, animations))
}

fn mesh_info(input: &Input, e: read::MeshEntry) -> Result<MeshInfo> {
    let prim = input.stage.prim(e.path.as_str());
    input.declare_clip_points(&prim)?;
    let times = input.sample_times(&prim, "points")?;
    let first = times.first().map(std::slice::from_ref);
    let points =
        input.read_vec3(&prim, "points", first).map(|p| p.first().map_or(0, Vec::len)).map_err(|e| e.to_string());
    let topology = input.topology(&prim);
    let faces = topology.as_ref().map(|t| t.counts.len()).map_err(|e| e.to_string());
    let settings = e.has_api.then(|| PrimSettings::read(input, &prim).map_err(|e| e.to_string()));
    let rest_refused = match (&settings, &topology, &points) {
        (Some(Ok(s)), Ok(topo), Ok(n)) => crate::input::layout::resolve(input, &prim, topo, *n, s).err(),
        _ => None,
    };
    let rest_advice = rest_refused.as_ref().and_then(crate::Error::advice);
    let rest_error = rest_refused.map(|e| e.to_string());
    let skinned = match crate::input::skel::summary(input, &prim) {
        Ok(s) => s.map(|s| {
            // The summary names where the poses come from; reading the skinning checks the binding.
            crate::input::skel::Skinned::read(input, &prim).map(|_| s).map_err(|e| e.to_string())
        }),
        Err(e) => Some(Err(e.to_string())),
    };
    Ok(MeshInfo {
        path: e.path,
        has_api: e.has_api,
        instance: e.instance,
        points,
        faces,
        times,
        settings,
        rest_error,
        rest_advice,
        skinned,
    })
}
