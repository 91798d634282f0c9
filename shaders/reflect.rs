//! build.rs's reading of a compiled shader: the bindings, push and uniform
//! blocks, specialisation constants and local size of a SPIR-V module, from
//! its names, decorations and type declarations (rspirv). Included by
//! build.rs (`#[path]`); not part of the library.

use std::collections::HashMap;

use rspirv::dr::{Instruction, Module, Operand};
use rspirv::spirv::{Decoration, ExecutionMode, Op, StorageClass};

/// A field of a generated struct: name, Rust type, offset and size in bytes.
#[derive(Debug, PartialEq)]
pub struct Field {
    /// The GLSL name.
    pub glsl: String,
    /// The Rust field name.
    pub name: String,
    pub ty: String,
    pub offset: usize,
    pub size: usize,
}

/// The names, decorations and type declarations of one SPIR-V module.
struct Reflection<'m> {
    names: HashMap<u32, String>,
    member_names: HashMap<(u32, u32), String>,
    offsets: HashMap<(u32, u32), usize>,
    /// (target, decoration) → the decoration's literal operand (0 if none).
    decorations: HashMap<(u32, Decoration), u32>,
    defs: HashMap<u32, &'m Instruction>,
}

fn literal(op: Option<&Operand>) -> u32 {
    match op {
        Some(Operand::LiteralBit32(v)) => *v,
        _ => 0,
    }
}

fn id(op: Option<&Operand>) -> u32 {
    match op {
        Some(Operand::IdRef(v)) => *v,
        _ => 0,
    }
}

impl<'m> Reflection<'m> {
    fn new(module: &'m Module) -> Reflection<'m> {
        let mut r = Reflection {
            names: HashMap::new(),
            member_names: HashMap::new(),
            offsets: HashMap::new(),
            decorations: HashMap::new(),
            defs: HashMap::new(),
        };
        for inst in &module.debug_names {
            let o = &inst.operands;
            match (inst.class.opcode, o.last()) {
                (Op::Name, Some(Operand::LiteralString(n))) => {
                    r.names.insert(id(o.first()), n.clone());
                }
                (Op::MemberName, Some(Operand::LiteralString(n))) => {
                    r.member_names
                        .insert((id(o.first()), literal(o.get(1))), n.clone());
                }
                _ => {}
            }
        }
        for inst in &module.annotations {
            let o = &inst.operands;
            match (inst.class.opcode, o.get(1), o.get(2)) {
                (Op::Decorate, Some(Operand::Decoration(d)), value) => {
                    r.decorations.insert((id(o.first()), *d), literal(value));
                }
                (Op::MemberDecorate, _, Some(Operand::Decoration(Decoration::Offset))) => {
                    let key = (id(o.first()), literal(o.get(1)));
                    r.offsets.insert(key, literal(o.get(3)) as usize);
                }
                _ => {}
            }
        }
        for inst in &module.types_global_values {
            if let Some(result) = inst.result_id {
                r.defs.insert(result, inst);
            }
        }
        r
    }

    fn def(&self, type_id: u32) -> Result<&'m Instruction, String> {
        self.defs
            .get(&type_id)
            .copied()
            .ok_or_else(|| format!("undefined id {type_id}"))
    }

    fn name(&self, target: u32) -> String {
        self.names.get(&target).cloned().unwrap_or_default()
    }

    /// A sampled image's descriptor kind: a texel buffer for `samplerBuffer`.
    fn sampled_kind(&self, sampled: &Instruction) -> Result<Kind, String> {
        let image = self.def(id(sampled.operands.first()))?;
        Ok(match image.operands.get(1) {
            Some(Operand::Dim(rspirv::spirv::Dim::DimBuffer)) => Kind::UniformTexelBuffer,
            _ => Kind::CombinedImageSampler,
        })
    }

    /// An image binding's dimensionality, whether it is arrayed and, for a
    /// storage image, its `vk::Format`; (0, false, None) for buffers.
    fn image_facts(
        &self,
        kind: Kind,
        def: &Instruction,
        name: &str,
    ) -> Result<(u8, bool, Option<&'static str>), String> {
        use rspirv::spirv::{Dim, ImageFormat as F};
        let image = match kind {
            Kind::CombinedImageSampler => self.def(id(def.operands.first()))?,
            Kind::StorageImage => def,
            _ => return Ok((0, false, None)),
        };
        let o = &image.operands;
        let dimensions = match o.get(1) {
            Some(Operand::Dim(Dim::Dim1D)) => 1,
            Some(Operand::Dim(Dim::Dim2D)) => 2,
            Some(Operand::Dim(Dim::Dim3D)) => 3,
            other => return Err(format!("{name}: unsupported image dimension {other:?}")),
        };
        let arrayed = literal(o.get(3)) == 1;
        if kind == Kind::CombinedImageSampler {
            return Ok((dimensions, arrayed, None));
        }
        if literal(o.get(5)) != 2 {
            return Err(format!(
                "{name}: a separate sampled image (use a combined sampler)"
            ));
        }
        let format = match o.get(6) {
            Some(Operand::ImageFormat(F::Rgba32f)) => "R32G32B32A32_SFLOAT",
            Some(Operand::ImageFormat(F::Rgba16f)) => "R16G16B16A16_SFLOAT",
            Some(Operand::ImageFormat(F::R32f)) => "R32_SFLOAT",
            other => return Err(format!("{name}: unsupported storage format {other:?}")),
        };
        Ok((dimensions, arrayed, Some(format)))
    }

    /// The Rust type of a 32-bit scalar or vector block member, with its size.
    fn rust_type(&self, type_id: u32) -> Result<(String, usize), String> {
        let t = self.def(type_id)?;
        let o = &t.operands;
        match (t.class.opcode, literal(o.first()), literal(o.get(1))) {
            (Op::TypeFloat, 32, _) => Ok(("f32".into(), 4)),
            (Op::TypeInt, 32, 1) => Ok(("i32".into(), 4)),
            (Op::TypeInt, 32, 0) => Ok(("u32".into(), 4)),
            (Op::TypeVector, _, n) => {
                let (scalar, size) = self.rust_type(id(o.first()))?;
                Ok((format!("[{scalar}; {n}]"), size * n as usize))
            }
            (op, ..) => Err(format!("unsupported block member type {op:?}")),
        }
    }

    /// The members of a uniform or push block, at their decorated offsets.
    fn block_fields(&self, struct_id: u32) -> Result<Vec<Field>, String> {
        let block = self.name(struct_id);
        let t = self.def(struct_id)?;
        if t.class.opcode != Op::TypeStruct {
            return Err(format!("{block} is not a block"));
        }
        (0..t.operands.len() as u32)
            .map(|m| {
                let name = self
                    .member_names
                    .get(&(struct_id, m))
                    .cloned()
                    .ok_or_else(|| format!("{block}: member {m} has no name"))?;
                let offset = *self
                    .offsets
                    .get(&(struct_id, m))
                    .ok_or_else(|| format!("{block}.{name}: no offset"))?;
                let (ty, size) = self
                    .rust_type(id(t.operands.get(m as usize)))
                    .map_err(|e| format!("{block}.{name}: {e}"))?;
                Ok(Field {
                    glsl: name.clone(),
                    name,
                    ty,
                    offset,
                    size,
                })
            })
            .collect()
    }
}
/// snake_case of a block's type name (`Counters` → `counters`).
fn snake(name: &str) -> String {
    let mut out = String::new();
    for (i, c) in name.chars().enumerate() {
        if c.is_uppercase() && i > 0 {
            out.push('_');
        }
        out.extend(c.to_lowercase());
    }
    out
}

/// What build.rs found in one module.
#[derive(Debug, Default, PartialEq)]
pub struct Interface {
    pub local_size: Option<[u32; 3]>,
    pub slots: Vec<SlotInfo>,
    pub uniforms: Vec<(String, Vec<Field>)>,
    pub push: Option<Vec<Field>>,
    pub spec: Vec<SpecInfo>,
}

/// The descriptor kinds voxray's shaders use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    CombinedImageSampler,
    StorageImage,
    UniformBuffer,
    StorageBuffer,
    /// A `samplerBuffer`.
    UniformTexelBuffer,
}

impl Kind {
    /// The `vk::DescriptorType` constant's name.
    pub fn vk(self) -> &'static str {
        match self {
            Kind::CombinedImageSampler => "COMBINED_IMAGE_SAMPLER",
            Kind::StorageImage => "STORAGE_IMAGE",
            Kind::UniformBuffer => "UNIFORM_BUFFER",
            Kind::StorageBuffer => "STORAGE_BUFFER",
            Kind::UniformTexelBuffer => "UNIFORM_TEXEL_BUFFER",
        }
    }
}

/// One binding of set 0.
#[derive(Debug, PartialEq)]
pub struct SlotInfo {
    pub binding: u32,
    /// The Rust field name in `Bindings`.
    pub field: String,
    /// The GLSL name (a block's type name, or the variable's).
    pub glsl: String,
    pub kind: Kind,
    /// An image's dimensionality (1, 2, 3); 0 for buffers.
    pub dimensions: u8,
    /// Whether the image is an array of 2D layers.
    pub arrayed: bool,
    /// A storage image's `vk::Format` constant name.
    pub format: Option<&'static str>,
}

/// One specialisation constant.
#[derive(Debug, PartialEq)]
pub struct SpecInfo {
    pub id: u32,
    /// The Rust field name in `Spec`.
    pub field: String,
    pub glsl: String,
    /// `u32`, `i32` or `crate::vk::Bool32`.
    pub rust: &'static str,
}

pub fn reflect(words: &[u32], shader: &str) -> Result<Interface, String> {
    let module =
        rspirv::dr::load_words(words).map_err(|e| format!("{shader}: unreadable SPIR-V: {e}"))?;
    let r = Reflection::new(&module);
    let mut out = Interface::default();
    for inst in &module.execution_modes {
        let o = &inst.operands;
        match o.get(1) {
            Some(Operand::ExecutionMode(ExecutionMode::LocalSize)) => {
                out.local_size = Some([2, 3, 4].map(|i| literal(o.get(i))));
            }
            Some(Operand::ExecutionMode(ExecutionMode::LocalSizeId)) => {
                return Err(format!("{shader}: local sizes must be literals"));
            }
            _ => {}
        }
    }
    // local_size_*_id makes the size a specialisation constant: the
    // WorkgroupSize built-in is then a spec-constant composite, which
    // overrides the literal mode.
    let spec_sized = module.annotations.iter().any(|a| {
        let built_in = a
            .operands
            .iter()
            .any(|o| matches!(o, Operand::BuiltIn(rspirv::spirv::BuiltIn::WorkgroupSize)));
        built_in
            && r.def(id(a.operands.first()))
                .is_ok_and(|d| d.class.opcode == Op::SpecConstantComposite)
    });
    if spec_sized {
        return Err(format!(
            "{shader}: local sizes must be literals (no local_size_*_id)"
        ));
    }
    for inst in &module.types_global_values {
        reflect_global(&r, inst, &mut out).map_err(|e| format!("{shader}: {e}"))?;
    }
    out.slots.sort_by_key(|s| s.binding);
    out.spec.sort_by_key(|s| s.id);
    for (i, slot) in out.slots.iter().enumerate() {
        if slot.binding != i as u32 {
            return Err(format!(
                "{shader}: bindings must be numbered 0, 1, 2 … without gaps ({} is binding {})",
                slot.glsl, slot.binding
            ));
        }
    }
    Ok(out)
}

/// Records a descriptor, push block or specialisation constant.
fn reflect_global(r: &Reflection, inst: &Instruction, out: &mut Interface) -> Result<(), String> {
    let Some(result) = inst.result_id else {
        return Ok(());
    };
    match inst.class.opcode {
        Op::SpecConstantTrue | Op::SpecConstantFalse => {
            reflect_spec(r, result, "crate::vk::Bool32", out)
        }
        Op::SpecConstant => match r.rust_type(inst.result_type.unwrap_or(0))?.0.as_str() {
            "u32" => reflect_spec(r, result, "u32", out),
            "i32" => reflect_spec(r, result, "i32", out),
            other => Err(format!("specialisation constant of type {other}")),
        },
        Op::Variable => reflect_variable(r, inst, result, out),
        _ => Ok(()),
    }
}

/// A specialisation constant: its id, name and Rust type.
fn reflect_spec(
    r: &Reflection,
    result: u32,
    rust: &'static str,
    out: &mut Interface,
) -> Result<(), String> {
    let name = r.name(result);
    let Some(&spec_id) = r.decorations.get(&(result, Decoration::SpecId)) else {
        return Ok(()); // a constant folded from specialisation constants
    };
    if name.is_empty() {
        return Err(format!("specialisation constant {spec_id} has no name"));
    }
    out.spec.push(SpecInfo {
        id: spec_id,
        field: name.to_lowercase(),
        glsl: name,
        rust,
    });
    Ok(())
}

/// A global variable: a descriptor binding of set 0, or the push block.
fn reflect_variable(
    r: &Reflection,
    inst: &Instruction,
    result: u32,
    out: &mut Interface,
) -> Result<(), String> {
    let pointer = r.def(inst.result_type.unwrap_or(0))?;
    let pointee = id(pointer.operands.get(1));
    let class = match inst.operands.first() {
        Some(Operand::StorageClass(c)) => *c,
        _ => return Ok(()),
    };
    let pointee_def = r.def(pointee)?;
    let buffer_block = r
        .decorations
        .contains_key(&(pointee, Decoration::BufferBlock));
    let kind = match (class, pointee_def.class.opcode) {
        (StorageClass::PushConstant, _) => {
            out.push = Some(r.block_fields(pointee)?);
            return Ok(());
        }
        (StorageClass::UniformConstant, Op::TypeSampledImage) => r.sampled_kind(pointee_def)?,
        (StorageClass::UniformConstant, Op::TypeImage) => Kind::StorageImage,
        (StorageClass::Uniform, _) if buffer_block => Kind::StorageBuffer,
        (StorageClass::Uniform, _) => Kind::UniformBuffer,
        (StorageClass::StorageBuffer, _) => Kind::StorageBuffer,
        (StorageClass::Input | StorageClass::Output | StorageClass::Private, _) => return Ok(()),
        (StorageClass::Workgroup | StorageClass::Function, _) => return Ok(()),
        (other, op) => {
            return Err(format!(
                "{}: unsupported resource {other:?} {op:?}",
                r.name(result)
            ))
        }
    };
    let (dimensions, arrayed, format) = r.image_facts(kind, pointee_def, &r.name(result))?;
    if r.decorations.get(&(result, Decoration::DescriptorSet)) != Some(&0) {
        return Err(format!("{} is not in descriptor set 0", r.name(result)));
    }
    let binding = r
        .decorations
        .get(&(result, Decoration::Binding))
        .copied()
        .ok_or_else(|| format!("{} has no binding", r.name(result)))?;
    // Blocks are named by their type, images by their variable (u_ dropped).
    let (glsl, field) = if pointee_def.class.opcode == Op::TypeStruct {
        let n = r.name(pointee);
        (n.clone(), snake(&n))
    } else {
        let n = r.name(result);
        (n.clone(), n.trim_start_matches("u_").to_string())
    };
    if kind == Kind::UniformBuffer {
        out.uniforms.push((glsl.clone(), r.block_fields(pointee)?));
    }
    out.slots.push(SlotInfo {
        binding,
        field,
        glsl,
        kind,
        dimensions,
        arrayed,
        format,
    });
    Ok(())
}
