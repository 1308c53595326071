//! The GPU contract, checked on the CPU (naga only, no adapter): every
//! module-scope constant of `shaders/render.wgsl` and of the test-only
//! `shaders/decode_test.wgsl` equals the Rust constant of the same name, and
//! every uniform and instance struct has the layout of the Rust type it
//! mirrors (naga's `Layouter` against `offset_of!` / `size_of`). Values are
//! compared exactly (f32 bit for bit), types may differ (a WGSL `f32`
//! divisor for a Rust integer). A WGSL constant or struct that is neither
//! compared here nor on an allow-list below fails, so a new one cannot slip
//! by unchecked.

use naga::{Expression, Handle, Literal, Module, TypeInner};
use octasplat_format as format;
use octasplat_player::{layout, render};
use std::collections::{BTreeMap, BTreeSet};
use std::mem::{offset_of, size_of};

/// The test-only compute shader; it is appended to the production source.
const DECODE_TEST_SOURCE: &str = include_str!("../../shaders/decode_test.wgsl");

/// Module-scope WGSL constants only the shaders use: no Rust counterpart.
const SHADER_INTERNAL_CONSTANTS: &[&str] = &[
    // decode_test.wgsl's `@workgroup_size`: tests/shaders.rs reads it back
    // from the entry point (naga), so the Rust side never restates it.
    "DECODE_WORKGROUP_SIZE",
];

/// WGSL structs that never meet Rust bytes.
const SHADER_INTERNAL_STRUCTS: &[&str] = &[
    // The vertex → fragment interface; both stages live in render.wgsl.
    "VertexOutput",
    // The return value of `decode_vertex`, a function-local value.
    "Decoded",
];

/// One scalar of a constant: its WGSL type and its value (exact in f64 for
/// every 32-bit integer and f32).
#[derive(Clone, Copy, Debug)]
struct Scalar {
    ty: &'static str,
    value: f64,
}

impl std::fmt::Display for Scalar {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.ty {
            "f32" => write!(f, "{:?}", self.value as f32),
            _ => write!(f, "{}", self.value),
        }
    }
}

/// `ty value` of a scalar, `[ty a, ty b, ..]` of a vector or array.
fn show(values: &[Scalar]) -> String {
    let items: Vec<String> = values.iter().map(|x| format!("{} {x}", x.ty)).collect();
    if items.len() == 1 {
        items[0].clone()
    } else {
        format!("[{}]", items.join(", "))
    }
}

/// The scalars of `init` in order (vector and array components flattened).
fn eval(module: &Module, name: &str, init: Handle<Expression>, out: &mut Vec<Scalar>) {
    match module.global_expressions[init] {
        Expression::Literal(l) => out.push(match l {
            Literal::U32(v) => Scalar {
                ty: "u32",
                value: v.into(),
            },
            Literal::I32(v) => Scalar {
                ty: "i32",
                value: v.into(),
            },
            Literal::F32(v) => Scalar {
                ty: "f32",
                value: v.into(),
            },
            Literal::Bool(v) => Scalar {
                ty: "bool",
                value: u8::from(v).into(),
            },
            other => panic!("WGSL constant {name}: give it a 32-bit or bool type, not {other:?}"),
        }),
        Expression::Compose { ref components, .. } => {
            for &c in components {
                eval(module, name, c, out);
            }
        }
        Expression::Splat { size, value } => {
            let mut one = Vec::new();
            eval(module, name, value, &mut one);
            for _ in 0..size as usize {
                out.extend_from_slice(&one);
            }
        }
        Expression::Constant(c) => eval(module, name, module.constants[c].init, out),
        ref other => panic!("WGSL constant {name}: cannot evaluate {other:?}"),
    }
}

/// Every module-scope constant of `module`, evaluated.
fn wgsl_constants(module: &Module) -> BTreeMap<String, Vec<Scalar>> {
    assert!(
        module.overrides.is_empty(),
        "WGSL `override` declarations are not part of the checked contract yet"
    );
    module
        .constants
        .iter()
        .map(|(_, c)| {
            let name = c.name.clone().expect("module-scope constants are named");
            let mut values = Vec::new();
            eval(module, &name, c.init, &mut values);
            (name, values)
        })
        .collect()
}

/// Names declared by a line-initial `const` in `src`: what naga must have
/// kept in `Module::constants` (a cross-check on the front end, so a constant
/// naga folded away is not silently missed).
fn declared_constants(src: &str) -> BTreeSet<String> {
    src.lines()
        .filter_map(|l| l.strip_prefix("const "))
        .map(|rest| {
            rest.split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .next()
                .unwrap()
                .to_string()
        })
        .collect()
}

/// A Rust constant's value as typed scalars.
trait Values {
    fn values(&self) -> Vec<Scalar>;
}
/// `Values` of scalar types: one scalar, named by its type (every value of these
/// constants is exact as an `f64`).
macro_rules! scalar_values {
    ($($t:ty),*) => {$(
        impl Values for $t {
            fn values(&self) -> Vec<Scalar> {
                vec![Scalar {
                    ty: stringify!($t),
                    value: *self as f64,
                }]
            }
        }
    )*};
}
scalar_values!(u32, i32, f32, usize);
impl<T: Values, const N: usize> Values for [T; N] {
    fn values(&self) -> Vec<Scalar> {
        self.iter().flat_map(Values::values).collect()
    }
}

/// `(name, Rust path, value)` of every Rust constant the shaders restate;
/// the WGSL constant has the same name.
macro_rules! rust_constants {
    ($($module:ident :: $name:ident),* $(,)?) => {
        vec![$((
            stringify!($name),
            concat!(stringify!($module), "::", stringify!($name)),
            Values::values(&$module::$name),
        )),*]
    };
}

fn rust_constants() -> Vec<(&'static str, &'static str, Vec<Scalar>)> {
    let mut constants = rust_constants![
        // The record's bit layout and divisors (format/src/codec.rs).
        format::RECORD_WORDS,
        format::VERTS_PER_SPLAT,
        format::BIT_POSITION,
        format::POSITION_BITS,
        format::POSITION_MAX,
        format::BIT_QUAT_IDX,
        format::QUAT_IDX_BITS,
        format::BIT_QUAT,
        format::QUAT_BITS,
        format::QUAT_MAX,
        format::QUAT_SCALE,
        format::BIT_SCALE,
        format::SCALE_BITS,
        format::SCALE_SHIFT,
        format::BIT_OMEGA,
        format::OMEGA_BITS,
        format::OMEGA_MAX,
        format::BIT_LIFT_RANGE,
        format::LIFT_RANGE_BITS,
        format::LIFT_RANGE,
        format::BIT_LIFT,
        format::LIFT_BITS,
        format::LIFT_MAX,
        format::BIT_NORMAL,
        format::NORMAL_BITS,
        format::NORMAL_MAX,
        // `Globals.mode`, `Globals.color_mode` (player/src/render.rs).
        render::SHADING_LIT,
        render::SHADING_WORLD_NORMALS,
        render::SHADING_VIEW_NORMALS,
        render::COLOR_MODE_RGB,
        render::COLOR_MODE_INTENSITY,
        render::COLOR_MODE_CLASSIFICATION,
        render::COLOR_MODE_ELEVATION,
        render::COLOR_MODE_NORMAL,
        render::COLOR_MODE_NONE,
        // `Globals.attr_mask` bits (player/src/layout.rs).
        layout::ATTR_RGBA,
        layout::ATTR_INTENSITY,
        layout::ATTR_CLASSIFICATION,
    ];
    // A known difference, pinned rather than hidden: the shader's `S` is
    // √2 − 1 correctly rounded to f32 (0.41421357), `format::S` is
    // `SQRT_2 − 1.0` in f32 arithmetic (0.41421354), one ulp lower. The CPU
    // decode (`ring`) and the GPU decode have always differed by that ulp;
    // making them equal changes rendered pixels (the sphere_rgba8 reference
    // image's bytes on lavapipe) or, on the Rust side, encoded bytes, so it
    // is left for a change that may alter outputs. Either side changing
    // fails here.
    constants.push((
        "S",
        "format::S.next_up()",
        Values::values(&format::S.next_up()),
    ));
    constants
}

fn parse(src: &str, name: &str) -> naga::Module {
    octasplat_testkit::validate_wgsl(src, name)
}

/// The production module and the test module (production + decode test).
fn modules() -> (Module, Module, String) {
    let production = parse(render::SHADER_SOURCE, "render.wgsl");
    let test_src = format!("{}\n{DECODE_TEST_SOURCE}", render::SHADER_SOURCE);
    let test = parse(&test_src, "render.wgsl + decode_test.wgsl");
    (production, test, test_src)
}

#[test]
fn every_wgsl_constant_equals_its_rust_constant() {
    let (_, module, src) = modules();
    let wgsl = wgsl_constants(&module);
    let declared = declared_constants(&src);
    let parsed: BTreeSet<String> = wgsl.keys().cloned().collect();
    assert_eq!(
        declared, parsed,
        "the line-initial `const`s of the WGSL and naga's module constants differ"
    );
    let rust = rust_constants();
    let mut failures = Vec::new();
    let mut compared = BTreeSet::new();
    for (name, path, value) in &rust {
        assert!(compared.insert(*name), "{name} is listed twice");
        assert!(
            !SHADER_INTERNAL_CONSTANTS.contains(name),
            "{name} is both compared and allow-listed"
        );
        match wgsl.get(*name) {
            None => failures.push(format!(
                "Rust {path} = {} has no WGSL constant {name}",
                show(value)
            )),
            Some(w) => {
                let same = w.len() == value.len()
                    && w.iter()
                        .zip(value)
                        .all(|(a, b)| a.value.to_bits() == b.value.to_bits());
                if !same {
                    failures.push(format!(
                        "WGSL constant {name} = {} differs from Rust {path} = {}",
                        show(w),
                        show(value)
                    ));
                }
            }
        }
    }
    for name in SHADER_INTERNAL_CONSTANTS {
        assert!(
            wgsl.contains_key(*name),
            "allow-listed {name} is no WGSL constant: drop it from the list"
        );
    }
    for (name, w) in &wgsl {
        if !compared.contains(name.as_str()) && !SHADER_INTERNAL_CONSTANTS.contains(&name.as_str())
        {
            failures.push(format!(
                "WGSL constant {name} = {} is neither compared with a Rust constant nor on \
                 SHADER_INTERNAL_CONSTANTS (player/tests/gpu_contract.rs)",
                show(w)
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "GPU contract:\n{}",
        failures.join("\n")
    );
    println!(
        "{} WGSL constants equal their Rust constants; {} shader-internal",
        compared.len(),
        SHADER_INTERNAL_CONSTANTS.len()
    );
}

/// A Rust `#[repr(C)]` struct's path, size and `(field, offset, size)`.
struct RustStruct {
    path: &'static str,
    size: usize,
    fields: Vec<(&'static str, usize, usize)>,
}

fn field_size<T, F>(_: fn(&T) -> &F) -> usize {
    size_of::<F>()
}

macro_rules! rust_struct {
    ($t:path { $($f:ident),* $(,)? }) => {
        RustStruct {
            path: stringify!($t),
            size: size_of::<$t>(),
            fields: vec![$((
                stringify!($f),
                offset_of!($t, $f),
                field_size::<$t, _>(|x| &x.$f),
            )),*],
        }
    };
}

/// `(member name, offset, size, alignment, location)` of each member of a
/// WGSL struct (naga's `Layouter`), and the struct's span.
#[allow(clippy::type_complexity)]
fn wgsl_struct(
    module: &Module,
    layouter: &naga::proc::Layouter,
    ty: Handle<naga::Type>,
) -> (Vec<(String, u32, u32, u32, Option<u32>)>, u32) {
    let TypeInner::Struct { ref members, span } = module.types[ty].inner else {
        panic!("not a struct");
    };
    let members = members
        .iter()
        .map(|m| {
            let location = match m.binding {
                Some(naga::Binding::Location { location, .. }) => Some(location),
                _ => None,
            };
            let l = layouter[m.ty];
            (
                m.name.clone().unwrap_or_default(),
                m.offset,
                l.size,
                l.alignment.round_up(1),
                location,
            )
        })
        .collect();
    (members, span)
}

/// The named struct types of `module`.
fn structs(module: &Module) -> BTreeMap<String, Handle<naga::Type>> {
    module
        .types
        .iter()
        .filter(|(_, t)| matches!(t.inner, TypeInner::Struct { .. }))
        .map(|(h, t)| (t.name.clone().expect("WGSL structs are named"), h))
        .collect()
}

#[test]
fn uniform_and_instance_structs_match_the_rust_structs() {
    let (module, test_module, _) = modules();
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    let all = structs(&module);
    let mut failures = Vec::new();
    let mut compared = BTreeSet::new();

    // Uniform blocks: byte for byte what the Rust `Pod` struct uploads.
    let uniforms: [(&str, RustStruct); 2] = [
        (
            "Globals",
            rust_struct!(render::Globals {
                view_proj,
                view,
                eye,
                base_color,
                mode,
                half_splats,
                color_mode,
                attr_mask,
                up,
                ramp,
            }),
        ),
        (
            "Node",
            rust_struct!(render::NodeUniforms {
                quant_min,
                quant_max
            }),
        ),
    ];
    for (name, rust) in &uniforms {
        compared.insert(name.to_string());
        let Some(&ty) = all.get(*name) else {
            failures.push(format!("no WGSL struct {name} (Rust {})", rust.path));
            continue;
        };
        let (members, span) = wgsl_struct(&module, &layouter, ty);
        if span as usize != rust.size {
            failures.push(format!(
                "WGSL struct {name} is {span} bytes, Rust {} {}",
                rust.path, rust.size
            ));
        }
        let struct_align = layouter[ty].alignment.round_up(1);
        if !span.is_multiple_of(struct_align.max(16)) {
            failures.push(format!(
                "WGSL struct {name}: span {span} is not a multiple of its uniform alignment"
            ));
        }
        let wgsl_names: Vec<&str> = members.iter().map(|m| m.0.as_str()).collect();
        let rust_names: Vec<&str> = rust.fields.iter().map(|f| f.0).collect();
        if wgsl_names != rust_names {
            failures.push(format!(
                "WGSL struct {name} members {wgsl_names:?} differ from Rust {} fields {rust_names:?}",
                rust.path
            ));
            continue;
        }
        for ((m, offset, size, align, _), (_, r_offset, r_size)) in members.iter().zip(&rust.fields)
        {
            if (*offset as usize, *size as usize) != (*r_offset, *r_size) {
                failures.push(format!(
                    "{name}.{m}: WGSL offset {offset} size {size}, Rust {}.{m} offset {r_offset} \
                     size {r_size}",
                    rust.path
                ));
            }
            if !r_offset.is_multiple_of(*align as usize) {
                failures.push(format!(
                    "{name}.{m}: Rust offset {r_offset} breaks the WGSL alignment {align}"
                ));
            }
        }
    }

    // The instance struct: the vertex attributes of `layout::SPLAT_LAYOUT`
    // over the 56-byte `octasplat_format::SplatRecord`, one per member.
    let splat = "SplatRecord";
    compared.insert(splat.to_string());
    match all.get(splat) {
        None => failures.push(format!("no WGSL struct {splat}")),
        Some(&ty) => {
            let (members, _) = wgsl_struct(&module, &layouter, ty);
            let attrs = layout::SPLAT_LAYOUT.attributes;
            if members.len() != attrs.len() {
                failures.push(format!(
                    "WGSL struct {splat} has {} members, layout::SPLAT_LAYOUT {} attributes",
                    members.len(),
                    attrs.len()
                ));
            }
            let mut end = 0;
            for (m, offset, size, _, location) in &members {
                let Some(a) = attrs.iter().find(|a| Some(a.shader_location) == *location) else {
                    failures.push(format!(
                        "{splat}.{m} (@location {location:?}) has no attribute in SPLAT_LAYOUT"
                    ));
                    continue;
                };
                if (u64::from(*offset), u64::from(*size)) != (a.offset, a.format.size()) {
                    failures.push(format!(
                        "{splat}.{m}: WGSL offset {offset} size {size}, SPLAT_LAYOUT location {} \
                         offset {} size {}",
                        a.shader_location,
                        a.offset,
                        a.format.size()
                    ));
                }
                end = end.max(u64::from(offset + size));
            }
            // The members tile the record (the WGSL span is rounded up to
            // the struct's 16-byte alignment; vertex inputs never use it).
            let record = size_of::<format::SplatRecord>() as u64;
            if (end, layout::SPLAT_LAYOUT.array_stride) != (record, record)
                || record != format::RECORD_BYTES as u64
            {
                failures.push(format!(
                    "{splat}: members end at {end}, SPLAT_LAYOUT stride {}, Rust SplatRecord {record} \
                     bytes, RECORD_BYTES {}",
                    layout::SPLAT_LAYOUT.array_stride,
                    format::RECORD_BYTES
                ));
            }
        }
    }

    // Every uniform block and every vertex-input struct is compared.
    let mut must: BTreeSet<String> = BTreeSet::new();
    for (_, g) in module.global_variables.iter() {
        if g.space == naga::AddressSpace::Uniform
            && let TypeInner::Struct { .. } = module.types[g.ty].inner
        {
            must.insert(module.types[g.ty].name.clone().unwrap());
        }
    }
    for ep in module
        .entry_points
        .iter()
        .filter(|e| e.stage == naga::ShaderStage::Vertex)
    {
        for arg in &ep.function.arguments {
            if let TypeInner::Struct { .. } = module.types[arg.ty].inner {
                must.insert(module.types[arg.ty].name.clone().unwrap());
            }
        }
    }
    for name in &must {
        if !compared.contains(name) {
            failures.push(format!(
                "WGSL struct {name} is a uniform block or vertex input the test does not compare"
            ));
        }
    }
    // Every struct (of the test module too) is compared or shader-internal.
    for name in structs(&test_module).keys() {
        let internal = SHADER_INTERNAL_STRUCTS.contains(&name.as_str());
        if internal && must.contains(name) {
            failures.push(format!("WGSL struct {name} is shared but allow-listed"));
        }
        if !internal && !compared.contains(name) {
            failures.push(format!(
                "WGSL struct {name} is neither compared nor on SHADER_INTERNAL_STRUCTS \
                 (player/tests/gpu_contract.rs)"
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "GPU contract:\n{}",
        failures.join("\n")
    );
}

#[test]
fn the_production_module_has_no_compute_or_storage() {
    let (module, test_module, _) = modules();
    for ep in &module.entry_points {
        assert!(
            matches!(
                ep.stage,
                naga::ShaderStage::Vertex | naga::ShaderStage::Fragment
            ),
            "render.wgsl entry point {} is {:?}: only vertex and fragment stages ship",
            ep.name,
            ep.stage
        );
    }
    // WebGL2: no storage buffers, every global is a uniform.
    for (_, g) in module.global_variables.iter() {
        assert_eq!(
            g.space,
            naga::AddressSpace::Uniform,
            "render.wgsl global {:?}",
            g.name
        );
    }
    assert!(
        test_module
            .entry_points
            .iter()
            .any(|e| e.name == "cs_decode_splats" && e.stage == naga::ShaderStage::Compute),
        "decode_test.wgsl defines cs_decode_splats"
    );
}
