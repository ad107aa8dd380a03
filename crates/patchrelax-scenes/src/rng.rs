//! Seeded randomness of the scenarios: the SplitMix64 generator (`patchrelax-meshgen`'s), so every scenario is
//! reproducible from its seed without a `rand` dependency, and the cache noise drawn from it.

pub use patchrelax_meshgen::SplitMix64;

/// `points` with Gaussian cache noise of RMS length `rms` per point (each axis `rms / √3`), drawn from `seed`.
pub fn cache_noise(points: &[glam::DVec3], rms: f64, seed: u64) -> Vec<glam::DVec3> {
    let mut rng = SplitMix64::new(seed);
    let sigma = rms / 3f64.sqrt();
    points.iter().map(|p| *p + glam::DVec3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()) * sigma).collect()
}
