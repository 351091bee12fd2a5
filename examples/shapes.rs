//! Writes the generated benchmark parts as part files:
//! `cargo run --release --example shapes -- OUT_DIR [N ...]` writes regular-N.json and
//! jagged-N.json (radius 40 mm) for each N (default 10000 100000).

use std::path::PathBuf;

use formcage::model::shapes;

fn main() {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().unwrap_or_else(|| "target/shapes".into()));
    let ns: Vec<usize> = {
        let v: Vec<usize> = args
            .map(|a| a.parse().expect("N: a whole number"))
            .collect();
        if v.is_empty() {
            vec![10_000, 100_000]
        } else {
            v
        }
    };
    std::fs::create_dir_all(&out).expect("create the folder");
    for n in ns {
        for (name, verts) in [
            ("regular", shapes::regular_vertices(n, 40.0)),
            ("jagged", shapes::jagged_vertices(n, 40.0)),
        ] {
            let json = serde_json::json!({"name": format!("{name}-{n}"), "units": "mm", "vertices": verts});
            let path = out.join(format!("{name}-{n}.json"));
            std::fs::write(&path, serde_json::to_string(&json).unwrap()).expect("write");
            println!("{}", path.display());
        }
    }
}
