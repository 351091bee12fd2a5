//! Every shader in shaders/ parses and validates with naga (the WGSL front end wgpu uses),
//! so a broken shader fails here with naga's message rather than at run time on a GPU.

use std::path::Path;

#[test]
fn every_wgsl_shader_validates() {
    let dir = shaders_dir();
    let mut seen = 0;
    let mut failures = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("shaders/ is readable") {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("wgsl") {
            continue;
        }
        seen += 1;
        let src = std::fs::read_to_string(&path).unwrap();
        let name = path.display().to_string();
        let module = match naga::front::wgsl::parse_str(&src) {
            Ok(m) => m,
            Err(e) => {
                failures.push(format!(
                    "{name}: parse error:\n{}",
                    e.emit_to_string_with_path(&src, &name)
                ));
                continue;
            }
        };
        let mut validator = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        );
        if let Err(e) = validator.validate(&module) {
            failures.push(format!(
                "{name}: validation error:\n{}",
                e.emit_to_string_with_path(&src, &name)
            ));
        }
    }
    assert!(seen > 0, "no .wgsl files in {}", dir.display());
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

/// The WGSL structs mirror src/eval/params.rs: same sizes as the Rust #[repr(C)] structs.
#[test]
fn wgsl_structs_match_rust_layout() {
    use formcage::eval::params::{EvalParams, Prim, Slab};
    let src = std::fs::read_to_string(shaders_dir().join("eval.wgsl")).unwrap();
    let module = naga::front::wgsl::parse_str(&src).unwrap();
    let mut validator = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    );
    let info = validator.validate(&module).unwrap();
    let _ = info;
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    let want = [
        ("EvalParams", std::mem::size_of::<EvalParams>()),
        ("Slab", std::mem::size_of::<Slab>()),
        ("Prim", std::mem::size_of::<Prim>()),
    ];
    for (name, size) in want {
        let (h, _) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("struct {name} missing from eval.wgsl"));
        assert_eq!(
            layouter[h].size as usize, size,
            "size of {name}: WGSL vs Rust"
        );
    }
    // The constants shared with the CPU side.
    for (name, value) in [
        ("PRIM_LINE", formcage::eval::params::PRIM_LINE),
        ("PRIM_ARC_UP", formcage::eval::params::PRIM_ARC_UP),
        ("PRIM_ARC_DOWN", formcage::eval::params::PRIM_ARC_DOWN),
        ("FLAG_HAS_D_MAX", formcage::eval::params::FLAG_HAS_D_MAX),
    ] {
        let line = format!("const {name}: u32 = {value}u;");
        assert!(
            src.contains(&line),
            "eval.wgsl lacks `{line}` (keep in sync with params.rs)"
        );
    }
}

/// The shader folder: the crate's, or ./shaders where the test binary runs from a copy of
/// the tree at another path (scripts/device-check.sh on a GPU machine).
fn shaders_dir() -> std::path::PathBuf {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    if d.is_dir() {
        d
    } else {
        Path::new("shaders").to_path_buf()
    }
}
