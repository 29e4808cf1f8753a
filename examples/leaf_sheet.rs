//! Writes the contact sheet of the built-in leaf drawings: `cargo run --example leaf_sheet -- docs/images/leaves.png`.

fn main() {
    let out = std::env::args().nth(1).unwrap_or_else(|| "leaves.png".into());
    let leaves: Vec<_> = leafsong::leaf::BUILTIN_NAMES
        .iter()
        .filter_map(|n| leafsong::leaf::builtin(n))
        .collect();
    let pm = leafsong::plot::leaf_sheet(&leaves);
    leafsong::plot::save_png(&pm, std::path::Path::new(&out)).unwrap_or_else(|e| panic!("{out}: {e}"));
    println!("wrote {out}");
}
