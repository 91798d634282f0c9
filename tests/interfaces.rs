//! The shader interfaces build.rs reflects from SPIR-V, held against an
//! independent reading of the GLSL source: every binding (number, name,
//! kind), local size, push and uniform block member (name, order, std140 /
//! std430 offset) and specialisation constant (name, constant_id). The
//! generated Rust structs are asserted against the reflection at compile
//! time; this test catches a reflection or generator that misreads the
//! shaders. A variant (`// variant NAME: DEFINE`) is read with its define.

use std::path::Path;

use voxray::render::passes::shaders::{
    bricks, classify, gradient, march, preint, shadow, voxels, Bricks, Classify, Gradient,
    GradientF32, March, MarchComposite, MarchExact, MarchReduce, MarchSurface, Preint, Shadow,
    Voxels,
};
use voxray::render::passes::shared;
use voxray::vk::{DescriptorType, Format, Shader, Specialization};

/// The shader's source with its includes spliced in and comments removed.
fn source(stem: &str) -> String {
    source_with(stem, &[])
}

/// The same with `defines` set: `#ifdef` / `#ifndef` / `#else` / `#endif`
/// keep the lines they select.
fn source_with(stem: &str, defines: &[&str]) -> String {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let text = std::fs::read_to_string(dir.join(format!("{stem}.comp"))).unwrap();
    flatten(&text, &dir.join("include"), defines)
}

fn flatten(text: &str, include: &Path, defines: &[&str]) -> String {
    let mut out = String::new();
    // Per open conditional: whether its current branch is kept.
    let mut kept: Vec<bool> = Vec::new();
    for line in text.lines() {
        let line = line.split("//").next().unwrap_or("");
        let directive = line.trim();
        if let Some(name) = directive.strip_prefix("#ifdef ") {
            kept.push(defines.contains(&name.trim()));
            continue;
        } else if let Some(name) = directive.strip_prefix("#ifndef ") {
            kept.push(!defines.contains(&name.trim()));
            continue;
        } else if directive == "#else" {
            let top = kept.last_mut().expect("#else inside a conditional");
            *top = !*top;
            continue;
        } else if directive == "#endif" {
            kept.pop().expect("#endif closes a conditional");
            continue;
        }
        if kept.contains(&false) {
            continue;
        }
        match directive.strip_prefix("#include \"") {
            Some(name) if name != "shared.glsl\"" => {
                let name = name.trim_end_matches('"');
                let inner = std::fs::read_to_string(include.join(name)).unwrap();
                out.push_str(&flatten(&inner, include, defines));
            }
            Some(_) => {}
            None => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    out
}

/// `key = value` pairs of a `layout(...)` qualifier.
fn layout_value(line: &str, key: &str) -> Option<u32> {
    let inside = line.split_once("layout(")?.1.split_once(')')?.0;
    inside.split(',').find_map(|kv| {
        let (k, v) = kv.split_once('=')?;
        (k.trim() == key).then(|| v.trim().parse().ok())?
    })
}

/// Size and alignment of a block member type (std140 = std430 for these).
fn size_align(ty: &str) -> (usize, usize) {
    let n = ty.chars().last().and_then(|c| c.to_digit(10)).unwrap_or(1) as usize;
    let n = if ty.contains("vec") { n } else { 1 };
    (4 * n, if n == 3 { 16 } else { 4 * n })
}

/// The members of the block whose declaration line contains `opening`,
/// with the offsets std140/std430 give them.
fn block_members(src: &str, opening: &str) -> Vec<(String, usize)> {
    let start = src.find(opening).expect("block declared") + opening.len();
    let body = &src[start..start + src[start..].find('}').unwrap()];
    let mut at = 0usize;
    body.split(';')
        .filter_map(|m| {
            let mut words = m.split_whitespace();
            let (ty, name) = (words.next()?, words.next()?);
            let (size, align) = size_align(ty);
            at = at.div_ceil(align) * align;
            let offset = at;
            at += size;
            Some((name.to_string(), offset))
        })
        .collect()
}

/// A binding as the GLSL declares it.
type Declared = (u32, String, DescriptorType, (u8, bool), Option<Format>);

/// An image type's dimensionality (`sampler3D`, `image2D`: 1, 2 or 3) and
/// whether it is an array (`sampler2DArray`).
fn dimensions(ty: &str) -> (u8, bool) {
    let (base, arrayed) = match ty.strip_suffix("Array") {
        Some(base) => (base, true),
        None => (ty, false),
    };
    let n = base
        .trim_end_matches('D')
        .chars()
        .last()
        .and_then(|c| c.to_digit(10))
        .unwrap_or(0) as u8;
    (n, arrayed)
}

/// A storage image's format from its layout qualifier.
fn storage_format(line: &str) -> Option<Format> {
    let inside = line.split_once("layout(")?.1.split_once(')')?.0;
    inside.split(',').find_map(|q| match q.trim() {
        "rgba32f" => Some(Format::R32G32B32A32_SFLOAT),
        "rgba16f" => Some(Format::R16G16B16A16_SFLOAT),
        "r32f" => Some(Format::R32_SFLOAT),
        _ => None,
    })
}

/// Every `binding = N` declaration: (N, name, kind, image dimensions and
/// arrayness, storage format).
fn bindings(src: &str) -> Vec<Declared> {
    let mut out: Vec<_> = src
        .lines()
        .filter_map(|line| {
            let binding = layout_value(line, "binding")?;
            let decl = line.split_once(')')?.1.trim();
            let words: Vec<&str> = decl
                .split(|c: char| c.is_whitespace() || c == ';' || c == '{')
                .filter(|w| !w.is_empty() && !["readonly", "writeonly"].contains(w))
                .collect();
            let (kind, name, dims, format) = match words.as_slice() {
                ["uniform", ty, name, ..] if ty.ends_with("samplerBuffer") => (
                    DescriptorType::UNIFORM_TEXEL_BUFFER,
                    *name,
                    (0, false),
                    None,
                ),
                ["uniform", ty, name, ..] if ty.starts_with("sampler") => (
                    DescriptorType::COMBINED_IMAGE_SAMPLER,
                    *name,
                    dimensions(ty),
                    None,
                ),
                ["uniform", ty, name, ..] if ty.starts_with("image") => (
                    DescriptorType::STORAGE_IMAGE,
                    *name,
                    dimensions(ty),
                    storage_format(line),
                ),
                ["uniform", block, ..] => {
                    (DescriptorType::UNIFORM_BUFFER, *block, (0, false), None)
                }
                ["buffer", block, ..] => (DescriptorType::STORAGE_BUFFER, *block, (0, false), None),
                other => panic!("unread declaration {other:?}"),
            };
            Some((binding, name.to_string(), kind, dims, format))
        })
        .collect();
    out.sort_by_key(|b| b.0);
    out
}

/// `layout(constant_id = N) const T NAME`: (N, NAME) in id order.
fn spec_constants(src: &str) -> Vec<(u32, String)> {
    let mut out: Vec<_> = src
        .lines()
        .filter_map(|line| {
            let id = layout_value(line, "constant_id")?;
            let name = line.split_once(')')?.1.split_whitespace().nth(2)?;
            Some((id, name.to_string()))
        })
        .collect();
    out.sort();
    out
}

fn local_size(src: &str) -> [u32; 3] {
    let line = src.lines().find(|l| l.contains("local_size_x")).unwrap();
    ["local_size_x", "local_size_y", "local_size_z"].map(|k| layout_value(line, k).unwrap_or(1))
}

/// Holds `S`'s generated interface against `stem.comp`'s source.
fn check<S: Shader>(stem: &str, push: &[(&str, usize)]) {
    check_variant::<S>(stem, (stem, &[]), push);
}

/// The same for the variant `name` of `stem.comp`, read with `defines`.
fn check_variant<S: Shader>(stem: &str, (name, defines): (&str, &[&str]), push: &[(&str, usize)]) {
    let src = source_with(stem, defines);
    assert_eq!(S::NAME, name);
    assert_eq!(S::LOCAL_SIZE, local_size(&src), "{stem}: local size");
    let slots: Vec<_> = (0u32..)
        .zip(S::SLOTS)
        .map(|(i, s)| {
            (
                i,
                s.name.to_string(),
                s.kind,
                (s.dimensions, s.arrayed),
                s.format,
            )
        })
        .collect();
    assert_eq!(slots, bindings(&src), "{stem}: bindings");
    let expected_push = if src.contains("push_constant") {
        block_members(&src, "uniform Push {")
    } else {
        Vec::new()
    };
    let push: Vec<_> = push.iter().map(|(n, o)| (n.to_string(), *o)).collect();
    assert_eq!(push, expected_push, "{stem}: push block");
    assert_eq!(
        std::mem::size_of::<S::Push>(),
        push_end(&src),
        "{stem}: push range"
    );
}

/// Where the push block's last member ends: the push range.
fn push_end(src: &str) -> usize {
    if !src.contains("push_constant") {
        return 0;
    }
    let start = src.find("uniform Push {").unwrap();
    let body = &src[start..start + src[start..].find('}').unwrap()];
    let last_type = body
        .split(';')
        .filter_map(|m| m.split_whitespace().next())
        .next_back()
        .unwrap_or("float");
    let members = block_members(src, "uniform Push {");
    members
        .last()
        .map_or(0, |(_, o)| o + size_align(last_type).0)
}

#[test]
fn every_shader_interface_matches_its_source() {
    check::<Bricks>("bricks", bricks::Push::FIELDS);
    check::<Classify>("classify", classify::Push::FIELDS);
    check::<Gradient>("gradient", gradient::Push::FIELDS);
    let f32 = ("gradient_f32", &["GRADIENT_F32"][..]);
    check_variant::<GradientF32>("gradient", f32, gradient::Push::FIELDS);
    check::<March>("march", &[]);
    check_variant::<MarchComposite>("march", ("march_composite", &["MARCH_COMPOSITE"]), &[]);
    check_variant::<MarchReduce>("march", ("march_reduce", &["MARCH_REDUCE"]), &[]);
    check_variant::<MarchSurface>("march", ("march_surface", &["MARCH_SURFACE"]), &[]);
    check_variant::<MarchExact>("march", ("march_exact", &["MARCH_EXACT"]), &[]);
    check::<Preint>("preint", preint::Push::FIELDS);
    check::<Shadow>("shadow", shadow::Push::FIELDS);
    check::<Voxels>("voxels", voxels::Push::FIELDS);
}

#[test]
fn the_march_params_block_matches_params_glsl() {
    let src = source("march");
    let expected = block_members(&src, "uniform Params {");
    let generated: Vec<_> = march::Params::FIELDS
        .iter()
        .map(|(n, o)| (n.to_string(), *o))
        .collect();
    assert_eq!(generated, expected);
    assert_eq!(std::mem::size_of::<march::Params>(), 16 * expected.len());
}

#[test]
fn march_specialisation_constants_keep_their_ids() {
    let expected = spec_constants(&source("march"));
    let ids: Vec<u32> = expected.iter().map(|(id, _)| *id).collect();
    assert_eq!(<march::Spec as Specialization>::IDS, ids.as_slice());
    let names: Vec<(u32, String)> = march::Spec::FIELDS
        .iter()
        .zip(<march::Spec as Specialization>::IDS)
        .map(|((n, offset), &id)| {
            assert_eq!(*offset as u32 % 4, 0);
            (id, n.to_string())
        })
        .collect();
    assert_eq!(names, expected);
    assert_eq!(std::mem::size_of::<march::Spec>(), 4 * expected.len());
}

/// The ids the Rust enums carry are the shared ones march.comp compares
/// against, and distinct.
#[test]
fn shared_constants_are_the_enums() {
    use voxray::render::{Classification, Mode, Shadows};
    assert_eq!(Mode::Iso as u32, shared::MODE_ISO);
    assert_eq!(Classification::Preint as u32, shared::CLASSIFY_PREINT);
    assert_eq!(Classification::Post.shader_id(true), shared::CLASSIFY_TF2D);
    assert_eq!(Shadows::Volume as u32, shared::SHADOWS_VOLUME);
    let values: std::collections::HashSet<u32> = Mode::ALL.iter().map(|m| *m as u32).collect();
    assert_eq!(
        values.len(),
        Mode::ALL.len(),
        "ray-function ids are distinct"
    );
}

/// The conditions of `if`s and loops in `src` that read the march's
/// Params (`P.`) and nothing that varies per invocation: every name in
/// them is `P.…`, an upper-case constant or a builtin below.
fn params_only_conditions(src: &str) -> Vec<String> {
    const NEUTRAL: [&str; 10] = [
        "abs", "any", "all", "min", "max", "uint", "int", "float", "bool", "true",
    ];
    let mut found = Vec::new();
    for keyword in ["if (", "for (", "while ("] {
        for (at, _) in src.match_indices(keyword) {
            let before = src[..at].chars().last();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue; // e.g. `elif (`
            }
            let open = at + keyword.len();
            let mut depth = 1;
            let end = src[open..]
                .char_indices()
                .find(|&(_, c)| {
                    depth += i32::from(c == '(') - i32::from(c == ')');
                    depth == 0
                })
                .map_or(src.len(), |(i, _)| open + i);
            let inner = &src[open..end];
            // A loop's condition: its middle clause, whose induction
            // variable (declared in the first) counts as alone too.
            let (condition, induction) = match keyword {
                "for (" => {
                    let init = inner.split(';').next().unwrap_or("");
                    let var = init
                        .split('=')
                        .next()
                        .and_then(|d| d.split_whitespace().last());
                    (inner.split(';').nth(1).unwrap_or(""), var)
                }
                _ => (inner, None),
            };
            let names: Vec<&str> = condition
                .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == '.'))
                .filter(|t| {
                    t.chars()
                        .next()
                        .is_some_and(|c| c.is_alphabetic() || c == '_')
                })
                .collect();
            let alone = |t: &&str| {
                t.starts_with("P.")
                    || NEUTRAL.contains(t)
                    || Some(*t) == induction
                    || t.chars()
                        .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
            };
            if names.iter().any(|t| t.starts_with("P.")) && names.iter().all(alone) {
                found.push(condition.trim().to_string());
            }
        }
    }
    found
}

/// No `if` or loop condition of the march reads Params alone: lavapipe
/// inlines such uniforms and recompiles the shader at every dispatch whose
/// Params differ, a compile per new camera (docs/performance.md). Per-scene
/// options are specialisation constants instead. The check itself finds
/// what it looks for: `if (P.slab.w > 0.0)`, as ray.glsl once had.
#[test]
fn no_march_condition_reads_params_alone() {
    let planted = "void f() { if (P.slab.w > 0.0) { } for (uint i = 0u; i < P.image.z; ++i) { } if (px.x >= P.image.x) { } }";
    assert_eq!(
        params_only_conditions(planted),
        ["P.slab.w > 0.0", "i < P.image.z"].map(String::from),
        "the check misses what it looks for"
    );
    let found = params_only_conditions(&source("march"));
    assert!(found.is_empty(), "conditions on Params alone: {found:?}");
}
