//! Writes seeds for the fuzz targets of `rootio/fuzz`: copies each ROOT file given into
//! `corpus/root_file/` and writes its uncompressed `TTree` and `StreamerInfo` payloads into
//! `corpus/root_metadata/`, under the current directory (run from `rootio/fuzz`):
//! `cargo run --release --features fuzzing --example fuzz_seeds -- FILE...`.

use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let files: Vec<String> = std::env::args().skip(1).collect();
    if files.is_empty() {
        return Err("usage: fuzz_seeds FILE...".into());
    }
    for dir in ["corpus/root_file", "corpus/root_metadata"] {
        std::fs::create_dir_all(dir)?;
    }
    for file in &files {
        let path = Path::new(file);
        let stem = path.file_stem().unwrap_or_default().to_string_lossy();
        std::fs::copy(path, format!("corpus/root_file/{stem}.root"))?;
        let seeds = hh4b_rootio::fuzzing::metadata_seeds(path)?;
        for (name, input) in &seeds {
            std::fs::write(format!("corpus/root_metadata/{stem}_{name}"), input)?;
        }
        println!("{file}: {} metadata seeds", seeds.len());
    }
    Ok(())
}
