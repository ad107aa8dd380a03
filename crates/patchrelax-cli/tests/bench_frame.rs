//! `patchrelax bench --frame`: the time to a finished frame on the skinned limb. At the docs size (about 2000
//! points) the defaults converge, so both rows (clean and cache noise) report the iterations used and pass the
//! check against K = 1000; the flag refuses the options of the other bench runs.

mod common;

use common::*;

#[test]
fn bench_frame_reports_both_limbs_at_their_limit() {
    let out = ok(&["bench", "--frame", "--vertices", "2000", "--threads", "1"]);
    assert!(out.contains("time to a finished frame"), "{out}");
    for scene in ["limb ", "limb_noisy "] {
        let row =
            out.lines().find(|l| l.trim_start().starts_with(scene)).unwrap_or_else(|| panic!("no {scene}row: {out}"));
        assert!(row.contains("yes (joint within 2 % of K 1000"), "{row}");
        assert!(!row.contains("(cap)"), "the docs-size limb converges before the cap: {row}");
    }
}

#[test]
fn bench_frame_refuses_the_peer_and_chunked_runs() {
    for extra in [["--peer-blender", "python3"], ["--chunk-frames", "2"]] {
        let out = run(&["bench", "--frame", extra[0], extra[1]]);
        assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(String::from_utf8_lossy(&out.stderr).contains("--frame"));
    }
}
