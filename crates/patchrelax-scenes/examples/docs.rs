//! Regenerates `docs/comparison.md` and its panels `docs/img/<scenario>.png`:
//! `cargo run --release -p patchrelax-scenes --example docs -- docs/`
fn main() {
    let docs = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "docs".to_string()));
    let size = patchrelax_scenes::Size::Large;
    for scenario in patchrelax_scenes::all_scenarios(size) {
        let table = patchrelax_scenes::compare(&scenario);
        println!("{}", table.to_text());
        let path = patchrelax_scenes::write_panel(&docs.join("img"), &scenario, &table).expect("write panel");
        println!("wrote {}", path.display());
    }
}
