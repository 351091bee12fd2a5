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

/// eval.wgsl, parsed and validated: the module whose interface the tests below check.
fn eval_module() -> (String, naga::Module) {
    let src = std::fs::read_to_string(shaders_dir().join("eval.wgsl")).unwrap();
    let module = naga::front::wgsl::parse_str(&src).unwrap();
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap();
    (src, module)
}

/// The loaded shader (`EVAL_WGSL`, what the pipeline compiles) is the file checked here.
#[test]
fn embedded_shader_is_the_checked_file() {
    let (src, _) = eval_module();
    assert_eq!(formcage::eval::gpu::EVAL_WGSL, src);
}

/// The scalar type naga gives a WGSL field of the same Rust type.
trait WgslScalar {
    const SCALAR: naga::Scalar;
}
impl WgslScalar for u32 {
    const SCALAR: naga::Scalar = naga::Scalar::U32;
}
impl WgslScalar for f32 {
    const SCALAR: naga::Scalar = naga::Scalar::F32;
}
fn scalar_of<T: WgslScalar>(_: &T) -> naga::Scalar {
    T::SCALAR
}

/// The layout of a Rust struct as the test compares it: its size and, per field by name,
/// the offset (`offset_of!`) and scalar type. The `let` destructures the struct without
/// `..`, so a field added to the Rust struct and not listed here fails to compile.
macro_rules! rust_layout {
    ($t:ident { $($f:ident),* $(,)? }) => {{
        let v: $t = bytemuck::Zeroable::zeroed();
        let $t { $($f: _),* } = v;
        (
            stringify!($t),
            std::mem::size_of::<$t>(),
            vec![$((stringify!($f), std::mem::offset_of!($t, $f), scalar_of(&v.$f))),*],
        )
    }};
}

/// Every struct shared with src/eval/params.rs has, in naga's layout of the WGSL, the same
/// size as the Rust #[repr(C)] struct and, field by field (by name), the same offset and
/// scalar type; neither side has a field the other lacks.
#[test]
fn wgsl_structs_match_rust_layout() {
    use formcage::eval::params::{EvalParams, Prim, Slab};
    let (_, module) = eval_module();
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    let shared = [
        rust_layout!(EvalParams {
            nx,
            rows,
            row0,
            flags,
            dx,
            d_min,
            d_max,
            _pad
        }),
        rust_layout!(Slab {
            start,
            end,
            prim_start,
            prim_count
        }),
        rust_layout!(Prim { kind, a, b, c }),
    ];
    for (name, size, fields) in shared {
        let (h, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("struct {name} missing from eval.wgsl"));
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("{name} in eval.wgsl is not a struct");
        };
        assert_eq!(*span as usize, size, "size of {name}: WGSL vs Rust");
        assert_eq!(
            layouter[h].size as usize, size,
            "layouter size of {name}: WGSL vs Rust"
        );
        let wgsl: Vec<&str> = members.iter().map(|m| m.name.as_deref().unwrap()).collect();
        let rust: Vec<&str> = fields.iter().map(|f| f.0).collect();
        let mut ws = wgsl.clone();
        let mut rs = rust.clone();
        ws.sort();
        rs.sort();
        assert_eq!(ws, rs, "fields of {name}: WGSL {wgsl:?} vs Rust {rust:?}");
        for (field, offset, scalar) in fields {
            let m = members
                .iter()
                .find(|m| m.name.as_deref() == Some(field))
                .unwrap();
            assert_eq!(
                m.offset as usize, offset,
                "offset of {name}.{field}: WGSL vs Rust"
            );
            assert_eq!(
                module.types[m.ty].inner,
                naga::TypeInner::Scalar(scalar),
                "type of {name}.{field}: WGSL vs Rust"
            );
        }
    }
    // The constants shared with the CPU side.
    for (name, value) in [
        ("PRIM_LINE", formcage::eval::params::PRIM_LINE),
        ("PRIM_ARC_UP", formcage::eval::params::PRIM_ARC_UP),
        ("PRIM_ARC_DOWN", formcage::eval::params::PRIM_ARC_DOWN),
        ("FLAG_HAS_D_MAX", formcage::eval::params::FLAG_HAS_D_MAX),
    ] {
        assert_eq!(
            wgsl_u32_const(&module, name),
            value,
            "{name}: WGSL vs params.rs"
        );
    }
}

/// The value of the WGSL `const name: u32`.
fn wgsl_u32_const(module: &naga::Module, name: &str) -> u32 {
    let (_, c) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("eval.wgsl lacks const {name}"));
    match module.global_expressions[c.init] {
        naga::Expression::Literal(naga::Literal::U32(v)) => v,
        ref e => panic!("const {name} of eval.wgsl is not a u32 literal: {e:?}"),
    }
}

/// The entry point the pipeline names exists, is a compute shader, and its
/// `@workgroup_size` (and the `WORKGROUP` constant its index arithmetic uses) is the
/// `WORKGROUP_SIZE` the dispatch divides by.
#[test]
fn workgroup_size_matches_dispatch() {
    use formcage::eval::gpu::{ENTRY_POINT, WORKGROUP_SIZE};
    let (_, module) = eval_module();
    let ep = module
        .entry_points
        .iter()
        .find(|e| e.name == ENTRY_POINT)
        .unwrap_or_else(|| panic!("eval.wgsl has no entry point {ENTRY_POINT}"));
    assert_eq!(ep.stage, naga::ShaderStage::Compute);
    assert_eq!(
        ep.workgroup_size,
        [WORKGROUP_SIZE, 1, 1],
        "@workgroup_size of {ENTRY_POINT} vs gpu::WORKGROUP_SIZE"
    );
    assert_eq!(
        wgsl_u32_const(&module, "WORKGROUP"),
        WORKGROUP_SIZE,
        "WGSL const WORKGROUP vs gpu::WORKGROUP_SIZE"
    );
}

/// `gpu::BINDINGS`, from which the bind group layout and every bind group are built, is
/// exactly the shader's resource variables: the same binding numbers in `BIND_GROUP`, the
/// same names, the same address spaces and access; and each binding's WGSL type holds the
/// Rust type the host writes into it (struct size, array stride).
#[test]
fn bindings_table_matches_shader() {
    use formcage::eval::gpu::{BindingKind, BINDINGS, BIND_GROUP};
    use formcage::eval::params::{EvalParams, Prim, Slab};
    use std::mem::size_of;
    let (_, module) = eval_module();
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    let vars: Vec<&naga::GlobalVariable> = module
        .global_variables
        .iter()
        .map(|(_, v)| v)
        .filter(|v| v.binding.is_some())
        .collect();
    assert_eq!(
        vars.len(),
        BINDINGS.len(),
        "eval.wgsl has {} bindings, gpu::BINDINGS {}",
        vars.len(),
        BINDINGS.len()
    );
    let mut numbers: Vec<u32> = BINDINGS.iter().map(|b| b.binding).collect();
    numbers.sort();
    numbers.dedup();
    assert_eq!(
        numbers.len(),
        BINDINGS.len(),
        "gpu::BINDINGS repeats a binding"
    );
    for b in BINDINGS {
        let v = vars
            .iter()
            .find(|v| v.binding.as_ref().unwrap().binding == b.binding)
            .unwrap_or_else(|| panic!("eval.wgsl has no @binding({})", b.binding));
        assert_eq!(
            v.binding.as_ref().unwrap().group,
            BIND_GROUP,
            "group of {}",
            b.name
        );
        assert_eq!(
            v.name.as_deref(),
            Some(b.name),
            "name of @binding({})",
            b.binding
        );
        let want = match b.kind {
            BindingKind::Uniform => naga::AddressSpace::Uniform,
            BindingKind::ReadOnlyStorage => naga::AddressSpace::Storage {
                access: naga::StorageAccess::LOAD,
            },
            BindingKind::Storage => naga::AddressSpace::Storage {
                access: naga::StorageAccess::LOAD | naga::StorageAccess::STORE,
            },
        };
        assert_eq!(v.space, want, "address space of {}", b.name);
        // What the host writes (or reads) through this binding, element by element.
        let (element, bytes) = match b.name {
            "params" => ("EvalParams", size_of::<EvalParams>()),
            "offsets" => ("u32", size_of::<u32>()),
            "slabs" => ("Slab", size_of::<Slab>()),
            "prims" => ("Prim", size_of::<Prim>()),
            "out_bits" => ("u32", size_of::<f32>()),
            other => panic!("test does not know binding {other}"),
        };
        let ty = &module.types[v.ty];
        match &ty.inner {
            naga::TypeInner::Array { base, stride, .. } => {
                assert_eq!(*stride as usize, bytes, "array stride of {}", b.name);
                let base = &module.types[*base];
                let base_name = match &base.inner {
                    naga::TypeInner::Scalar(s) if *s == naga::Scalar::U32 => Some("u32"),
                    _ => base.name.as_deref(),
                };
                assert_eq!(base_name, Some(element), "element type of {}", b.name);
            }
            naga::TypeInner::Struct { .. } => {
                assert_eq!(ty.name.as_deref(), Some(element), "type of {}", b.name);
                assert_eq!(layouter[v.ty].size as usize, bytes, "size of {}", b.name);
            }
            other => panic!("binding {} has an unexpected type {other:?}", b.name),
        }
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
