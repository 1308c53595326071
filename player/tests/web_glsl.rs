//! The web player's WebGL2 shaders (`web/src/generated/*.glsl`) are naga's
//! GLSL ES 3.00 translation of `shaders/render.wgsl`, entry point by entry
//! point, so the WebGPU path (which loads the WGSL itself) and the WebGL2
//! fallback cannot drift apart. No coordinate-space adjustment: the web
//! player maps WebGPU's 0..1 depth to GL's −1..1 in the matrix it uploads.
//!
//! After a change to the WGSL, regenerate with
//! `OCTASPLAT_BLESS_GLSL=1 cargo test --release -p octasplat-player --test web_glsl`
//! (and rebuild `web/dist` with `npm run build --prefix web`).

use naga::back::glsl;
use std::path::PathBuf;

/// Entry point, stage and the committed file of each translated shader.
const SHADERS: [(&str, naga::ShaderStage, &str); 3] = [
    ("vs_splat", naga::ShaderStage::Vertex, "vs_splat.vert.glsl"),
    (
        "vs_splat_attrs",
        naga::ShaderStage::Vertex,
        "vs_splat_attrs.vert.glsl",
    ),
    ("fs_main", naga::ShaderStage::Fragment, "fs_main.frag.glsl"),
];

fn generated_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../web/src/generated")
}

/// naga's GLSL ES 3.00 (WebGL) for one entry point of `shaders/render.wgsl`.
fn translate(entry: &str, stage: naga::ShaderStage) -> String {
    let module = naga::front::wgsl::parse_str(octasplat_player::render::SHADER_SOURCE)
        .unwrap_or_else(|e| panic!("shaders/render.wgsl does not parse: {e}"));
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("shaders/render.wgsl does not validate: {e:?}"));
    let options = glsl::Options {
        version: glsl::Version::Embedded {
            version: 300,
            is_webgl: true,
        },
        writer_flags: glsl::WriterFlags::empty(),
        ..Default::default()
    };
    let pipeline = glsl::PipelineOptions {
        shader_stage: stage,
        entry_point: entry.to_string(),
        multiview: None,
    };
    let mut out = String::new();
    glsl::Writer::new(
        &mut out,
        &module,
        &info,
        &options,
        &pipeline,
        naga::proc::BoundsCheckPolicies::default(),
    )
    .unwrap_or_else(|e| panic!("{entry}: no GLSL writer: {e}"))
    .write()
    .unwrap_or_else(|e| panic!("{entry}: GLSL translation failed: {e}"));
    out
}

#[test]
fn web_glsl_is_nagas_translation_of_the_wgsl() {
    let bless = std::env::var("OCTASPLAT_BLESS_GLSL").is_ok_and(|v| v == "1");
    let mut stale = Vec::new();
    for (entry, stage, file) in SHADERS {
        let glsl = translate(entry, stage);
        assert!(
            glsl.starts_with("#version 300 es"),
            "{entry}: not GLSL ES 3.00"
        );
        let path = generated_dir().join(file);
        if bless {
            std::fs::write(&path, &glsl)
                .unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
            continue;
        }
        let committed = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        if committed != glsl {
            stale.push(path.display().to_string());
        }
    }
    assert!(
        stale.is_empty(),
        "the web player's GLSL differs from naga's translation of shaders/render.wgsl: {stale:?}; \
         regenerate with OCTASPLAT_BLESS_GLSL=1 cargo test --release -p octasplat-player --test web_glsl, \
         then npm run build --prefix web"
    );
}
