//! Compiles every `shaders/*.comp` to SPIR-V with glslang, into `OUT_DIR`.
//!
//! Includes resolve against `shaders/include/`. A compile error fails the
//! build with the shader's file and line.

use std::fs;
use std::path::{Path, PathBuf};

use glslang::include::{IncludeHandler, IncludeResult, IncludeType};
use glslang::{
    Compiler, CompilerOptions, ShaderInput, ShaderSource, ShaderStage, SourceLanguage,
    SpirvVersion, Target, VulkanVersion,
};

struct Includes {
    dir: PathBuf,
}

impl IncludeHandler for Includes {
    fn include(
        &mut self,
        _ty: IncludeType,
        header_name: &str,
        _includer_name: &str,
        _include_depth: usize,
    ) -> Option<IncludeResult> {
        let path = self.dir.join(header_name);
        let data = fs::read_to_string(&path).ok()?;
        Some(IncludeResult {
            name: format!("shaders/include/{header_name}"),
            data,
        })
    }
}

fn compile(compiler: &Compiler, path: &Path, include_dir: &Path) -> Result<Vec<u32>, String> {
    let text = fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let source = ShaderSource::from(text);
    let options = CompilerOptions {
        source_language: SourceLanguage::GLSL,
        target: Target::Vulkan {
            version: VulkanVersion::Vulkan1_1,
            spirv_version: SpirvVersion::SPIRV1_3,
        },
        ..CompilerOptions::default()
    };
    let mut includes = Includes {
        dir: include_dir.to_path_buf(),
    };
    let name = format!(
        "shaders/{}",
        path.file_name().unwrap_or_default().to_string_lossy()
    );
    // glslang names the top-level source "0"; say which file it is.
    let locate =
        |e: glslang::error::GlslangError| e.to_string().replace(" 0:", &format!(" {name}:"));
    let input = ShaderInput::new(
        &source,
        ShaderStage::Compute,
        &options,
        None::<&[(&str, Option<&str>)]>,
        Some(&mut includes),
    )
    .map_err(locate)?;
    let shader = compiler.create_shader(input).map_err(locate)?;
    shader.compile().map_err(locate)
}

fn main() {
    let root =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let shader_dir = root.join("shaders");
    let include_dir = shader_dir.join("include");
    println!("cargo:rerun-if-changed=shaders");

    let compiler = Compiler::acquire().expect("glslang initialises once per process");
    let mut failures = Vec::new();
    let mut entries: Vec<PathBuf> = fs::read_dir(&shader_dir)
        .expect("shaders/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "comp"))
        .collect();
    entries.sort();
    for path in &entries {
        match compile(compiler, path, &include_dir) {
            Ok(words) => {
                let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
                let stem = path.file_stem().unwrap_or_default().to_string_lossy();
                fs::write(out.join(format!("{stem}.spv")), bytes).expect("OUT_DIR is writable");
            }
            Err(message) => failures.push(message),
        }
    }
    if !failures.is_empty() {
        for f in &failures {
            eprintln!("{f}");
        }
        panic!("{} shader(s) failed to compile (see above)", failures.len());
    }
}
