//! Hollow crate layers (`points` samples read one at a time from the file): values equal openusd's full read bit
//! for bit at every stage time — samples, between samples (interpolated), outside them, held or linear — through a
//! sublayer offset and a reference with offset and scale; and the positioned check of a crate file refuses what
//! the in-memory check refuses, with the same reason.

use patchrelax_usd::authoring::Scene;
use patchrelax_usd::input::read::{Input, open_with};
use patchrelax_usd::openusd::sdf::{self, Value};
use patchrelax_usd::openusd::usd;
use patchrelax_usd::usdc::guard::{check_usdc, check_usdc_file};
use std::path::{Path, PathBuf};

struct Dir(PathBuf);

impl Dir {
    fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("patchrelax-hollow-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Dir(d)
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A deterministic pseudo-random sequence.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
}

const N: usize = 40; // 41 x 41 = 1681 vertices, 20 KB per sample

fn grid() -> (Vec<i32>, Vec<i32>, Vec<[f32; 3]>) {
    let m = patchrelax_meshgen::grid(N + 1, N + 1, |c, r| glam::DVec3::new(c as f64, r as f64, 0.0));
    let rest = m.points_f32();
    (m.counts, m.indices, rest)
}

/// `big.usdc` (a mesh with 9 `points` samples at non-uniform times, a time-sampled `velocities` and
/// `primvars:restShape`), `mid.usda`
/// referencing it with offset 10 and scale 2, and `root.usda` sublayering both (the crate with offset 3 and
/// scale 0.5).
fn scene(dir: &Path) -> PathBuf {
    let (counts, indices, rest) = grid();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let times = [1.0, 2.0, 3.5, 4.0, 7.25, 8.0, 9.0, 12.0, 13.0];
    let samples: Vec<(f64, Vec<[f32; 3]>)> = times
        .iter()
        .map(|&t| (t, rest.iter().map(|p| [p[0] + rng.unit(), p[1] + rng.unit(), rng.unit()]).collect()))
        .collect();
    let mut big = Scene::new();
    big.mesh("/M", &counts, &indices, None, &samples).unwrap();
    // Velocities of their own (arrays equal to the points' would be shared by the crate writer and kept whole).
    let velocities: Vec<(f64, Vec<[f32; 3]>)> =
        samples[..3].iter().map(|(t, p)| (*t, p.iter().map(|v| [-v[1], v[0], 2.0 * v[2]]).collect())).collect();
    big.points("/M", "velocities", "vector3f[]", None, &velocities).unwrap();
    // A time-sampled 3-vector attribute of another name is never hollowed (read whole, as before).
    big.points("/M", "primvars:restShape", "point3f[]", None, &samples[3..5]).unwrap();
    big.write(&dir.join("big.usdc")).unwrap();

    let mut mid = Scene::new();
    mid.def("/A", "").unwrap();
    mid.reference("/A", "./big.usdc", "/M", 10.0, 2.0).unwrap();
    mid.write(&dir.join("mid.usda")).unwrap();

    let mut root = Scene::new();
    root.sublayers(&["./mid.usda", "./big.usdc"]);
    root.metadata(
        "subLayerOffsets",
        Value::LayerOffsetVec(vec![sdf::LayerOffset::new(0.0, 1.0), sdf::LayerOffset::new(3.0, 0.5)]),
    );
    root.write(&dir.join("root.usda")).unwrap();
    dir.join("root.usda")
}

/// Every stage sample time, the midpoints between them, and times before the first and after the last.
fn probe_times(input: &Input, prim: &usd::Prim) -> Vec<f64> {
    let times = input.sample_times(prim, "points").unwrap();
    assert!(times.len() > 2, "{times:?}");
    let mut out = vec![times[0] - 5.0, times[times.len() - 1] + 5.0];
    for w in times.windows(2) {
        out.extend([w[0], 0.5 * (w[0] + w[1]), w[0] + 0.3 * (w[1] - w[0])]);
    }
    out.push(times[times.len() - 1]);
    out
}

fn bits(points: &[Vec<[f32; 3]>]) -> Vec<u32> {
    points.iter().flatten().flatten().map(|x| x.to_bits()).collect()
}

fn hollow_equals_full(interpolation: usd::InterpolationType) {
    let dir = Dir::new(&format!("{interpolation:?}"));
    let root = scene(&dir.0);
    let full = open_with(&root, None).unwrap_or_else(|e| panic!("{e}"));
    let hollow = open_with(&root, Some(0)).unwrap_or_else(|e| panic!("{e}"));
    for input in [&full, &hollow] {
        input.stage.set_interpolation_type(interpolation);
    }
    assert!(!full.reads_hollow());
    for path in ["/M", "/A"] {
        let (pf, ph) = (full.mesh(path).unwrap(), hollow.mesh(path).unwrap());
        let times = probe_times(&full, &pf);
        assert_eq!(times, probe_times(&hollow, &ph));
        let want = full.read_vec3(&pf, "points", Some(&times)).unwrap();
        assert!(want.iter().all(|p| p.len() == (N + 1) * (N + 1)));
        assert!(hollow.reads_hollow(), "the crate layer was not read hollow");
        let got = hollow.read_vec3(&ph, "points", Some(&times)).unwrap();
        assert_eq!(bits(&got), bits(&want), "{path} at {times:?}");
        assert!(!hollow.reopened_full(), "{path}: served by the fallback full read, not per sample");
        // Velocities are hollowed too and read per sample; another name is read as before; both equal a full read.
        for name in ["velocities", "primvars:restShape"] {
            let v = |i: &Input, p: &usd::Prim| i.read_vec3(p, name, Some(&times[..6])).unwrap();
            let want = v(&full, &pf);
            assert!(want.iter().all(|p| p.len() == (N + 1) * (N + 1)), "{name}");
            assert_eq!(bits(&v(&hollow, &ph)), bits(&want), "{path}.{name}");
        }
        assert!(!hollow.reopened_full(), "{path}: velocities were served by the fallback full read");
    }
    // The sublayered crate's samples at stage times 3 + 0.5 t, the referenced ones at 10 + 2 t.
    let m = hollow.mesh("/M").unwrap();
    assert_eq!(hollow.sample_times(&m, "points").unwrap()[..2], [3.5, 4.0]);
    let a = hollow.mesh("/A").unwrap();
    assert_eq!(hollow.sample_times(&a, "points").unwrap()[..2], [12.0, 14.0]);
}

#[test]
fn hollow_reads_equal_full_reads_linear() {
    hollow_equals_full(usd::InterpolationType::Linear);
}

#[test]
fn hollow_reads_equal_full_reads_held() {
    hollow_equals_full(usd::InterpolationType::Held);
}

#[test]
fn positioned_check_refuses_what_the_in_memory_check_refuses() {
    let dir = Dir::new("check");
    scene(&dir.0);
    let seed = std::fs::read(dir.0.join("big.usdc")).unwrap();
    let file = dir.0.join("m.usdc");
    let f = std::fs::File::open(dir.0.join("big.usdc")).unwrap();
    let holes = check_usdc_file(&f, seed.len() as u64, 0).unwrap();
    assert!(!holes.ranges.is_empty());
    let mut rng = Rng(7);
    let mut refused = 0;
    for k in 0..400 {
        let mut bytes = seed.clone();
        // Patch a little-endian u64 with a large or small value: a sample's count header, or anywhere in the
        // structural part (values, sections and table of contents, after the samples' payloads).
        let tail = holes.ranges.last().unwrap().1 as usize;
        let at = match k % 2 {
            0 => holes.ranges[rng.next() as usize % holes.ranges.len()].0 as usize,
            _ => tail + (rng.next() as usize % (bytes.len() - 8 - tail)),
        };
        let value: u64 = match k % 3 {
            0 => 1 << (40 + rng.next() % 22),
            1 => rng.next() % 4096,
            _ => rng.next(),
        };
        bytes[at..at + 8].copy_from_slice(&value.to_le_bytes());
        std::fs::write(&file, &bytes).unwrap();
        let f = std::fs::File::open(&file).unwrap();
        let in_memory = check_usdc(&bytes);
        let positioned = check_usdc_file(&f, bytes.len() as u64, 0).map(drop);
        assert_eq!(positioned, in_memory, "patch {value:#x} at byte {at}");
        refused += in_memory.is_err() as usize;
    }
    assert!(refused > 20, "only {refused} mutations refused: the campaign tests nothing");
}

#[test]
fn crafted_sample_count_in_a_hollow_layer_is_refused() {
    let dir = Dir::new("crafted");
    let root = scene(&dir.0);
    let big = dir.0.join("big.usdc");
    let f = std::fs::File::open(&big).unwrap();
    let holes = check_usdc_file(&f, f.metadata().unwrap().len(), 0).unwrap();
    // The 9 points and 3 velocities samples are left out, the restShape samples are not.
    assert_eq!(holes.specs, vec!["/M.points".to_owned(), "/M.velocities".to_owned()]);
    assert_eq!(holes.ranges.len(), 12);
    // A sample's element count patched to 2^60: the reader would abort on the allocation.
    let mut bytes = std::fs::read(&big).unwrap();
    let at = holes.ranges[4].0 as usize;
    bytes[at..at + 8].copy_from_slice(&(1u64 << 60).to_le_bytes());
    std::fs::write(&big, &bytes).unwrap();
    let err = match open_with(&root, Some(0)) {
        Ok(input) => input.check_composition().map(|_| "opened".to_owned()).unwrap_or_else(|e| e.to_string()),
        Err(e) => e.to_string(),
    };
    assert!(err.contains("big.usdc") && err.contains("claims 1152921504606846976 elements"), "{err}");
}

#[test]
fn a_hollow_sample_with_the_wrong_point_count_is_named() {
    let dir = Dir::new("count");
    let (counts, indices, rest) = grid();
    let pose = |t: f32| rest.iter().map(|p| [p[0], p[1], t]).collect::<Vec<_>>();
    let mut samples: Vec<(f64, Vec<[f32; 3]>)> = (1..=6).map(|t| (t as f64, pose(t as f32))).collect();
    samples[3].1.truncate(rest.len() - 1);
    let mut big = Scene::new();
    big.mesh("/M", &counts, &indices, Some(&rest), &samples).unwrap();
    big.patch_relax("/M", &[("layout", Value::token("restTime")), ("restTime", Value::Double(1.0))], None).unwrap();
    let input = dir.0.join("big.usdc");
    big.write(&input).unwrap();
    let job = patchrelax_usd::Job {
        input: input.clone(),
        output: dir.0.join("out.usda"),
        hollow_above: Some(0),
        ..Default::default()
    };
    let err = patchrelax_usd::run(&job, &|_| {}).map(|_| ()).unwrap_err().to_string();
    assert!(err.contains("big.usdc") && err.contains("/M") && err.contains("time 4"), "{err}");
    assert!(!dir.0.join("out.usda").exists());
    // The samples (distinct from the default) are left out of the layer's hollow read.
    let f = std::fs::File::open(&input).unwrap();
    assert_eq!(check_usdc_file(&f, f.metadata().unwrap().len(), 0).unwrap().specs, ["/M.points"]);
    println!("{err}");
}

#[test]
fn time_sampled_normals_are_read_hollow_and_keep_their_smoothing_groups() {
    // faceVarying normals sampled at every frame, with a hard edge down the middle of a creased grid: the
    // recomputed normals keep the two smoothing groups only if the earliest sample is read (from the file, when
    // hollow).
    let dir = Dir::new("normals");
    let (counts, indices, rest) = grid();
    let frames: Vec<(f64, Vec<[f32; 3]>)> = (1..=4)
        .map(|t| {
            let bend = 0.2 * t as f32;
            (t as f64, rest.iter().map(|p| [p[0], p[1], bend * (p[0] - N as f32 / 2.0).abs()]).collect())
        })
        .collect();
    let hard: Vec<[f32; 3]> = (0..N * N)
        .flat_map(|f| std::iter::repeat_n(if f % N < N / 2 { [-0.5, 0.0, 1.0] } else { [0.5, 0.0, 1.0] }, 4))
        .collect();
    let write = |name: &str, normals: &[[f32; 3]]| {
        let samples: Vec<(f64, Vec<[f32; 3]>)> = frames.iter().map(|(t, _)| (*t, normals.to_vec())).collect();
        let mut big = Scene::new();
        big.mesh("/M", &counts, &indices, Some(&rest), &frames).unwrap();
        big.points("/M", "normals", "normal3f[]", None, &samples).unwrap();
        big.property_field("/M", "normals", "interpolation", Value::token("faceVarying")).unwrap();
        big.patch_relax("/M", &[("layout", Value::token("current")), ("alpha", Value::Double(0.0))], None).unwrap();
        let input = dir.0.join(name);
        big.write(&input).unwrap();
        input
    };
    let relax = |input: &Path, hollow_above: Option<u64>, name: &str| {
        let output = dir.0.join(name);
        let job =
            patchrelax_usd::Job { input: input.to_owned(), output: output.clone(), hollow_above, ..Default::default() };
        patchrelax_usd::run(&job, &|_| {}).unwrap_or_else(|e| panic!("{e}"));
        let out = open_with(&output, None).unwrap();
        let m = out.prim("/M").unwrap();
        let times = out.sample_times(&m, "normals").unwrap();
        out.read_vec3(&m, "normals", Some(&times)).unwrap()
    };
    let input = write("big.usdc", &hard);
    let f = std::fs::File::open(&input).unwrap();
    let specs = check_usdc_file(&f, f.metadata().unwrap().len(), 0).unwrap().specs;
    assert!(specs.contains(&"/M.normals".to_owned()), "normals samples not left out: {specs:?}");
    let (full, hollow) = (relax(&input, None, "full.usda"), relax(&input, Some(0), "hollow.usda"));
    assert_eq!(full.len(), 4);
    assert_eq!(bits(&hollow), bits(&full));
    // The groups matter: one group (all corner normals equal) recomputes other normals, so an earliest sample
    // that was not read (an empty array: no groups) could not give the same bits.
    let smooth = write("smooth.usdc", &vec![[0.0, 0.0, 1.0]; hard.len()]);
    assert_ne!(bits(&relax(&smooth, Some(0), "smooth.usda")), bits(&full), "the hard edge made no difference");
}
