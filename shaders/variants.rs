//! Shader variants for build.rs: a shader lists them one a line,
//! `// variant NAME: DEFINE`, and is compiled again with `#define DEFINE`
//! as `NAME`. A variant may differ from its base only in its storage
//! images' formats; it gets a type of its own (its SPIR-V, its slots) that
//! shares the base's generated structs.

use std::fmt::Write as _;

use crate::reflect::Interface;
use crate::{type_name, write_impl};

/// The variants a shader asks for, one line each: `// variant NAME: DEFINE`
/// compiles it again with `#define DEFINE` as `NAME`.
pub fn listed(text: &str) -> Vec<(String, String)> {
    text.lines()
        .filter_map(|l| l.strip_prefix("// variant "))
        .filter_map(|l| l.split_once(':'))
        .map(|(name, define)| (name.trim().to_string(), define.trim().to_string()))
        .collect()
}

/// Variant `name` of `stem`, whose interface is `base`'s but for its
/// storage images' formats (else an error): a type of its own (its SPIR-V,
/// its slots) sharing the base's structs.
pub fn generate(
    stem: &str,
    name: &str,
    base: &Interface,
    mut variant: Interface,
) -> Result<String, String> {
    let formats: Vec<_> = variant.slots.iter().map(|s| s.format).collect();
    for (v, b) in variant.slots.iter_mut().zip(&base.slots) {
        v.format = b.format;
    }
    if variant != *base {
        return Err(format!(
            "shaders/{stem}.comp: variant {name} changes more than storage formats"
        ));
    }
    for (v, f) in variant.slots.iter_mut().zip(formats) {
        v.format = f;
    }
    let local = base.local_size.unwrap_or([1, 1, 1]);
    let push = if base.push.is_some() {
        format!("{stem}::Push")
    } else {
        "()".into()
    };
    let spec = if base.spec.is_empty() {
        "()".into()
    } else {
        format!("{stem}::Spec")
    };
    let ty = type_name(name);
    let mut m = String::new();
    let _ = writeln!(
        m,
        "/// `shaders/{stem}.comp` compiled as `{name}`: its interface but for storage formats."
    );
    let _ = writeln!(m, "pub struct {ty};");
    write_impl(
        &mut m,
        &ty,
        name,
        &variant.slots,
        local,
        [&push, &spec, stem],
    );
    Ok(m)
}
