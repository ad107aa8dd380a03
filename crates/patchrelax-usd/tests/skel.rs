//! UsdSkel input through the in-memory paths: a `--live` recipe of a skinned character relaxes to the same layer
//! as a baked run (points at the animation's stage times, `skel:skeleton` blocked), and the rigid prior the
//! processor derives from the skin weights. The asset is `tests/data/skel/` (written by
//! `tests/python/skel_assets.py` with Pixar's USD; `tests/python/test_skel.py` checks its skinning against pxr).

use patchrelax_usd::input::read;
use patchrelax_usd::input::skel::Skinned;
use std::path::{Path, PathBuf};

struct Dir(PathBuf);

impl Dir {
    fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("patchrelax-skel-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/skel");
        for f in ["limb.usda", "shot.usda"] {
            std::fs::copy(data.join(f), d.join(f)).unwrap();
        }
        Dir(d)
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

const ARM: &str = "/Shot/Limb/Arm";
const FORE: &str = "/Shot/Limb/Fore";
const TIMES: [f64; 5] = [102.0, 104.0, 106.0, 108.0, 110.0];

fn points(layer: &Path, prim: &str) -> Vec<Vec<[f32; 3]>> {
    let input = read::open(layer).unwrap();
    let p = input.stage.prim(prim);
    assert_eq!(input.sample_times(&p, "points").unwrap(), TIMES);
    input.read_vec3(&p, "points", Some(&TIMES)).unwrap()
}

#[test]
fn a_live_recipe_of_a_skinned_character_equals_a_baked_run() {
    let dir = Dir::new("live");
    let job = patchrelax_usd::Job {
        input: dir.0.join("shot.usda"),
        output: dir.0.join("live.patchrelax"),
        prims: vec![ARM.into(), FORE.into()],
        overrides: patchrelax_usd::Overrides { iterations: Some(4), ..Default::default() },
        ..Default::default()
    };
    patchrelax_usd::recipe::write_live(&job, &|_| {}).unwrap();
    let text = patchrelax_usd::recipe::relax(&job.output).unwrap();
    assert_eq!(text.matches("rel skel:skeleton = None").count(), 2, "{text}");
    let live = dir.0.join("live.usda");
    std::fs::write(&live, text).unwrap();
    let baked = patchrelax_usd::Job { output: dir.0.join("baked.usda"), ..job.clone() };
    patchrelax_usd::run(&baked, &|_| {}).unwrap();
    for prim in [ARM, FORE] {
        assert_eq!(points(&live, prim), points(&baked.output, prim), "{prim}");
    }
}

#[test]
fn the_rigid_prior_is_one_on_single_joint_vertices_and_lower_in_blend_zones() {
    let dir = Dir::new("prior");
    let input = read::open(&dir.0.join("shot.usda")).unwrap();
    let arm = Skinned::read(&input, &input.mesh(ARM).unwrap()).unwrap().expect("the arm is skinned");
    assert_eq!(arm.rigid_prior.len(), arm.bind.len());
    assert_eq!(arm.normalised, 0);
    assert!(arm.rigid_prior.iter().all(|&p| p > 0.3 && p <= 1.0), "{:?}", arm.rigid_prior);
    // The tube's rings: x < 1.1 and x > 2.8 follow one joint (1.0); the elbow blend (1.1..1.9) goes down to 0.5.
    for (p, v) in arm.rigid_prior.iter().zip(&arm.bind) {
        let x = v[0] + 0.25; // skeleton space (geomBindTransform)
        if !(1.05..=2.85).contains(&x) {
            assert_eq!(*p, 1.0, "x {x}");
        }
    }
    let blended = arm.rigid_prior.iter().filter(|&&p| p < 0.9).count();
    assert!(blended >= 16, "{blended} blend-zone vertices");
}

#[test]
fn the_rest_of_a_skinned_mesh_is_its_bind_pose_in_skeleton_space() {
    let dir = Dir::new("bind");
    let input = read::open(&dir.0.join("shot.usda")).unwrap();
    let arm = Skinned::read(&input, &input.mesh(ARM).unwrap()).unwrap().unwrap();
    // The arm's geomBindTransform translates by 0.25 along x; the first animation sample is the bind pose.
    let bind = arm.bind_pose();
    for (b, p) in bind.iter().zip(&arm.bind) {
        assert_eq!(*b, [p[0] + 0.25, p[1], p[2]]);
    }
    let first = arm.pose(&input, Some(TIMES[0])).unwrap();
    let far = first.iter().zip(&bind).map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f32::max));
    assert!(far.fold(0.0, f32::max) < 1e-5);
}
