//! WGSL sources parsed and validated with naga, so shader tests need no GPU.

/// Parse `src` as WGSL and validate it with every check on; panics naming `name`
/// with naga's report on failure.
pub fn validate_wgsl(src: &str, name: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(src)));
    module
}
