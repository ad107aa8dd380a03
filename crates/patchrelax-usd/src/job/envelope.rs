//! The envelope: how much of the relaxation a frame keeps, `output = input + envelope · (relaxed − input)`.

/// `relaxed ← input + envelope · (relaxed − input)`, per coordinate in f64 (envelope 0 gives the input back exactly).
pub(super) fn blend(relaxed: &mut [[f32; 3]], input: &[[f32; 3]], envelope: f64) {
    for (r, p) in relaxed.iter_mut().zip(input) {
        for k in 0..3 {
            let (a, b) = (f64::from(p[k]), f64::from(r[k]));
            r[k] = (a + envelope * (b - a)) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_zero_gives_the_input_back_one_the_relaxed_half_the_midpoint() {
        let input = [[1.0f32, -2.0, 0.1], [3.0, 4.0, 5.0]];
        let relaxed = [[2.0f32, 2.0, 0.3], [3.0, 0.0, 7.0]];
        for (envelope, want) in [(0.0, input), (1.0, relaxed), (0.5, [[1.5, 0.0, 0.2], [3.0, 2.0, 6.0]])] {
            let mut r = relaxed;
            blend(&mut r, &input, envelope);
            for (got, want) in r.iter().flatten().zip(want.iter().flatten()) {
                assert!((got - want).abs() <= 1e-6, "envelope {envelope}: {got} against {want}");
            }
        }
        let mut r = relaxed;
        blend(&mut r, &input, 0.0);
        assert_eq!(r, input, "envelope 0 is exact, not just close");
    }
}
