//! Process CPU time, for the benchmarks' per-CPU-second rates (`patchrelax bench`, `cargo bench`, the throughput
//! example): wall times on a shared machine move with its load, the CPU time a run consumed does not. Not used by
//! the method itself.

/// CPU time consumed so far by all threads of this process, in seconds, from each task's
/// `/proc/self/task/*/schedstat` (NaN where `/proc` is missing).
pub fn cpu_seconds() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else { return f64::NAN };
    let mut ns = 0u64;
    for task in tasks.flatten() {
        if let Ok(stat) = std::fs::read_to_string(task.path().join("schedstat")) {
            ns += stat.split_whitespace().next().and_then(|t| t.parse::<u64>().ok()).unwrap_or(0);
        }
    }
    ns as f64 * 1e-9
}

#[cfg(test)]
mod tests {
    use super::cpu_seconds;

    #[test]
    fn cpu_time_grows_with_work_and_not_with_sleep() {
        if !std::path::Path::new("/proc/self/task").exists() {
            eprintln!("skipped: no /proc on this system, cpu_seconds is NaN there");
            return;
        }
        let start = cpu_seconds();
        let t = std::time::Instant::now();
        let mut x = 1u64;
        // Spin until 60 ms of CPU time are counted (a loaded machine gives this thread less than its wall time), or
        // give up after 10 s of wall time.
        while cpu_seconds() - start < 0.06 && t.elapsed().as_secs() < 10 {
            for _ in 0..10_000 {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            }
        }
        std::hint::black_box(x);
        let busy = cpu_seconds() - start;
        assert!(busy > 0.02, "{:?} of spinning counted as {busy} s", t.elapsed());
        let before = cpu_seconds();
        std::thread::sleep(std::time::Duration::from_millis(60));
        let idle = cpu_seconds() - before;
        assert!(idle < busy, "sleeping counted as {idle} s of CPU, spinning as {busy} s");
    }
}
