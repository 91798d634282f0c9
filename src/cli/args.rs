//! The command line: `voxray render | info | devices`.

use std::path::PathBuf;

use crate::render::{
    Brick, Classification, Compositing, Gradients, Integration, Mode, Sampling, Shadows,
    TableSizes, TexelFormat, ViewAxis,
};
use crate::volume::{Component, DType, NanPolicy, Phantom};
use clap::{Args, Parser, Subcommand, ValueEnum};

use super::named::Named;
use super::parse::{
    finite_f32, finite_f64, parse_brick, parse_component, parse_crop, parse_dtype, parse_f64x2,
    parse_f64x3, parse_level, parse_light, parse_nan, parse_size, parse_u32x3, parse_window,
    tolerance, Light,
};
use super::sweep::Method;

/// `--version`: the crate's, and whether mpirun can share frames out.
#[cfg(feature = "mpi")]
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (mpi: sort-last across ranks)");
#[cfg(not(feature = "mpi"))]
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (no mpi feature)");

#[derive(Parser, Debug)]
#[command(
    name = "voxray",
    version = VERSION,
    about = "Headless direct volume rendering in Vulkan compute"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a volume (or the built-in head) to a PNG or EXR image.
    Render(Box<RenderArgs>),
    /// Time a scene over ray steps, with and without empty-space skipping.
    Bench(Box<BenchArgs>),
    /// Chart accuracy against speed: each method at each step, against a reference image.
    Sweep(Box<SweepArgs>),
    /// Print a volume's geometry and value range as one JSON object.
    Info {
        volume: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// List the Vulkan devices.
    Devices,
    /// Resolve a transfer function (preset or file) and write it as JSON.
    Tf {
        /// A preset name or a TF file.
        #[arg(required_unless_present = "list")]
        tf: Option<String>,
        /// List the presets, one per line with where its numbers come from.
        #[arg(long, conflicts_with_all = ["window", "output", "volume"])]
        list: bool,
        /// Window LO,HI of the gray preset (default: the volume's range, else 0,1).
        #[arg(long, value_parser = parse_window, allow_hyphen_values = true)]
        window: Option<[f64; 2]>,
        /// Output: .json (the TF file format) or .png (a picture over the volume's histogram);
        /// standard output (JSON) when absent.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Volume whose histogram the picture shows (and whose range sets the gray window).
        #[arg(long)]
        volume: Option<PathBuf>,
        #[command(flatten)]
        read: ReadArgs,
    },
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnOff {
    On,
    Off,
}

#[derive(Args, Debug, Clone)]
pub struct ReadArgs {
    /// Raw volume: dimensions X,Y,Z.
    #[arg(help_heading = "Input", long, value_parser = parse_u32x3)]
    pub dims: Option<[u32; 3]>,
    /// Raw volume: element type (u8 i8 u16 i16 u32 i32 f32 f64).
    #[arg(help_heading = "Input", long, value_parser = parse_dtype)]
    pub dtype: Option<DType>,
    /// Voxel spacing SX,SY,SZ (raw volumes; default 1,1,1).
    #[arg(help_heading = "Input", long, value_parser = parse_f64x3)]
    pub spacing: Option<[f64; 3]>,
    /// Raw volume: bytes to skip before the data.
    #[arg(help_heading = "Input", long, default_value_t = 0)]
    pub header_bytes: u64,
    /// Raw volume: big-endian elements.
    #[arg(help_heading = "Input", long)]
    pub big_endian: bool,
    /// Raw volume: values per voxel, interleaved (a vector volume).
    #[arg(help_heading = "Input", long, default_value_t = 1)]
    pub components: u32,
    /// Of a vector volume, render component N (from 0) or `magnitude` (the default).
    #[arg(help_heading = "Input", long, default_value = "magnitude", value_parser = parse_component)]
    pub component: Component,
    /// NaN/Inf voxels: `reject` the file (default), or map NaN to `zero`, `min`
    /// (the smallest finite value) or a number; ±Inf become the largest/smallest finite value.
    #[arg(help_heading = "Input", long, default_value = "reject", allow_hyphen_values = true, value_parser = parse_nan)]
    pub nan: NanPolicy,
    /// DICOM folder holding several series: the one to read, by Series
    /// Instance UID or by its number in the list voxray prints.
    #[arg(help_heading = "Input", long)]
    pub series: Option<String>,
    /// Refuse data files a header names outside its own folder (links
    /// followed), for services that render uploaded files.
    #[arg(help_heading = "Input", long)]
    pub confine_data: bool,
}

/// What the camera frames.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fit {
    /// The box of the voxels the scene can show (the TF's visible values).
    Content,
    /// The volume's whole box.
    Box,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Skip {
    /// On where it pays on lavapipe: composite, iso, distance; MIP and MinIP from 2^20 voxels;
    /// the mean there too where a quarter of the voxels sit at the minimum (sampled only).
    Auto,
    On,
    Off,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// More volumes, rendered the same way on one device (-o then needs {stem}).
    #[arg(help_heading = "Input", value_name = "MORE")]
    pub more: Vec<PathBuf>,
    /// Output image, .png (8-bit over the background) or .exr (linear RGBA32F).
    /// Several frames: an animated PNG, or a file per frame with %03d
    /// (frames/%03d.png); several volumes: {stem} is each one's file stem.
    #[arg(short, long, default_value = "voxray.png")]
    pub output: PathBuf,
    /// N frames around the vertical axis, 360/N degrees apart from --azimuth
    /// (elevation kept).
    #[arg(help_heading = "Camera", long, value_parser = clap::value_parser!(u32).range(1..=3600), conflicts_with_all = ["cameras", "view", "camera_position"])]
    pub orbit: Option<u32>,
    /// A camera path: a JSON list of cameras, each with any of azimuth,
    /// elevation, zoom, fov, ortho, view, camera_position, focal_point, up, roll.
    #[arg(help_heading = "Camera", long)]
    pub cameras: Option<PathBuf>,
    /// Print timing and memory as JSON, or write it to FILE.
    #[arg(long, num_args = 0..=1)]
    pub stats: Option<Option<PathBuf>>,
    /// Render in pieces whose textures each fit SIZE bytes of device memory
    /// (e.g. 256MiB, 2G; plain: bytes), one after another on one device,
    /// composited to the image of the whole volume.
    #[arg(help_heading = "Performance", long, value_name = "SIZE", value_parser = super::parse::parse_bytes, conflicts_with = "tolerance")]
    pub device_memory: Option<u64>,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Timed renders per configuration, after one warm-up.
    #[arg(long, default_value_t = 5)]
    pub repeat: u32,
    /// Ray steps (voxels) to time, comma separated.
    #[arg(long, default_value = "0.25,0.5,1,2", value_delimiter = ',', value_parser = finite_f64, conflicts_with = "step")]
    pub steps: Vec<f64>,
    /// Also write the results as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// What `voxray sweep` measures error against.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reference {
    /// Post-classification at --reference-step.
    Fine,
    /// A phantom's analytic field, ray cast in f64 on the CPU.
    Exact,
    /// The trilinear field integrated exactly (`--integration exact`): the
    /// limit of sampling as δ → 0, for mip, minip, average, distance and iso.
    Cells,
}

#[derive(Args, Debug)]
pub struct SweepArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Ray steps (voxels), comma separated.
    #[arg(
        long,
        default_value = "0.0625,0.125,0.25,0.5,1,2,4",
        value_delimiter = ',',
        value_parser = finite_f64,
        conflicts_with = "step"
    )]
    pub steps: Vec<f64>,
    /// Methods: post, pre, preint (composite classification), jitter (post with --jitter 1),
    /// view-slices, object-slices (post with that --sampling), norefine (iso/distance
    /// with --refine 0; `post` is the refined default), shadow-ray, shadow-volume.
    #[arg(long, default_value = "post,preint,pre", value_delimiter = ',', value_parser = Named::<Method>::new())]
    pub methods: Vec<Method>,
    /// Reference image: `fine` (post-classification at --reference-step) or `exact`
    /// (a phantom's analytic field ray cast in f64 on the CPU: blob, sphere, slab, marschner-lobb).
    #[arg(long, value_enum, default_value = "fine")]
    pub reference: Reference,
    /// Step of the `fine` reference, in voxels (with shadow methods: shadow rays at this step).
    #[arg(long, default_value_t = super::tolerance::REFERENCE_STEP, value_parser = finite_f64)]
    pub reference_step: f64,
    /// Timed renders per point (median), after one warm-up.
    #[arg(long, default_value_t = 3)]
    pub repeat: u32,
    /// CSV of the results.
    #[arg(short, long, default_value = "sweep.csv")]
    pub output: PathBuf,
    /// Also draw the chart (PNG): error against time, and error against step.
    #[arg(long)]
    pub chart: Option<PathBuf>,
    /// Instead of methods, the error each source adds at each step: the step
    /// (every other source exact, against the reference), early termination,
    /// the TF and pre-integration table sizes, R16 texels, RGBA16F gradients,
    /// and with `--reference exact` the trilinear reconstruction.
    #[arg(long, conflicts_with = "methods")]
    pub sources: bool,
}

/// What to render and how: shared by `render` and `bench`.
#[derive(Args, Debug, Clone)]
pub struct SceneArgs {
    /// Volume file (.nrrd/.nhdr, .nii/.nii.gz/.hdr, .mha/.mhd, .dcm or a DICOM folder, a .json
    /// sidecar, or .raw with --dims/--dtype). None: the built-in head.
    #[arg(help_heading = "Input", help_heading = "Input")]
    pub volume: Option<PathBuf>,
    /// Image size WxH in pixels; WIDTHx or xHEIGHT sizes the other side from
    /// the view (an axis view's face; an orbit is square).
    #[arg(help_heading = "Output", long, default_value = "512x512", value_parser = parse_size)]
    pub size: (Option<u32>, Option<u32>),
    /// Image width in pixels (instead of --size; alone, the height follows the view).
    #[arg(help_heading = "Output", long, conflicts_with = "size", value_parser = clap::value_parser!(u32).range(1..))]
    pub width: Option<u32>,
    /// Image height in pixels (instead of --size; alone, the width follows the view).
    #[arg(help_heading = "Output", long, conflicts_with = "size", value_parser = clap::value_parser!(u32).range(1..))]
    pub height: Option<u32>,
    /// Ray function.
    #[arg(help_heading = "Transfer function", long, default_value = "composite", value_parser = Named::<Mode>::new())]
    pub mode: Mode,
    /// Transfer function: a preset name or a JSON file.
    #[arg(help_heading = "Transfer function", long)]
    pub tf: Option<String>,
    /// Window LO,HI of the gray preset (data units; world units in distance mode).
    #[arg(help_heading = "Transfer function", long, value_parser = parse_window, allow_hyphen_values = true)]
    pub window: Option<[f64; 2]>,
    /// The window as CENTRE,WIDTH (radiology's level and width): LO,HI = C ∓ W/2.
    #[arg(help_heading = "Transfer function", long, value_parser = parse_level, allow_hyphen_values = true, conflicts_with = "window")]
    pub level: Option<[f64; 2]>,
    /// Move every point of the TF by this many data units (3D Slicer's preset shift).
    #[arg(help_heading = "Transfer function", long, allow_hyphen_values = true, value_parser = finite_f64)]
    pub shift: Option<f64>,
    /// Isovalue σ for distance and iso (data units).
    #[arg(help_heading = "Transfer function", long, allow_hyphen_values = true, value_parser = finite_f64)]
    pub iso: Option<f64>,
    /// Ray step in voxels (of the smallest spacing).
    #[arg(help_heading = "Quality", long, default_value_t = 0.5, value_parser = finite_f64)]
    pub step: f64,
    /// The cheapest step, classification, integration and early exit whose error,
    /// estimated on a sparse subset of this scene's rays, is at most E (RMSE of
    /// premultiplied RGB, display units 0-1); `--stats` reports the estimate and the choice.
    #[arg(help_heading = "Quality", long, value_name = "E", value_parser = tolerance)]
    pub tolerance: Option<f64>,
    /// Gradient-normal shading (composite and iso).
    #[arg(help_heading = "Quality", long, value_enum, default_value = "on")]
    pub shading: OnOff,
    /// Light: `headlight` (along the view) or a world direction X,Y,Z toward the light.
    #[arg(help_heading = "Quality",
        long,
        visible_alias = "light-dir",
        default_value = "headlight",
        allow_hyphen_values = true,
        value_parser = parse_light
    )]
    pub light: Light,
    /// Blinn–Phong ambient coefficient.
    #[arg(help_heading = "Quality", long, default_value_t = 0.15, value_parser = finite_f32)]
    pub ambient: f32,
    /// Blinn–Phong diffuse coefficient.
    #[arg(help_heading = "Quality", long, default_value_t = 0.7, value_parser = finite_f32)]
    pub diffuse: f32,
    /// Blinn–Phong specular coefficient.
    #[arg(help_heading = "Quality", long, default_value_t = 0.25, value_parser = finite_f32)]
    pub specular: f32,
    /// Blinn–Phong specular exponent.
    #[arg(help_heading = "Quality", long, default_value_t = 24.0, value_parser = finite_f32)]
    pub shininess: f32,
    /// Orbit: degrees about the vertical (+z) axis; 0 looks from the front
    /// (−y, the face of LPS data), positive turns toward the patient's left.
    #[arg(help_heading = "Camera", long, default_value_t = 30.0, allow_hyphen_values = true, value_parser = finite_f64)]
    pub azimuth: f64,
    /// Orbit: degrees above the horizontal plane.
    #[arg(help_heading = "Camera", long, default_value_t = 20.0, allow_hyphen_values = true, value_parser = finite_f64)]
    pub elevation: f64,
    /// Greater than 1 moves closer (perspective) or narrows the view (orthographic, --view).
    #[arg(help_heading = "Camera", long, default_value_t = 1.0, value_parser = finite_f64)]
    pub zoom: f64,
    /// Field of view of the perspective camera across the image's narrower side, degrees.
    #[arg(help_heading = "Camera", long, default_value_t = 30.0, value_parser = finite_f64)]
    pub fov: f64,
    /// Orthographic instead of perspective.
    #[arg(help_heading = "Camera", long)]
    pub ortho: bool,
    /// Axis or anatomical view framing one face of the box (orthographic;
    /// --zoom applies): x -x y -y z -z, anterior posterior left right
    /// superior inferior, or axial coronal sagittal (radiological display).
    #[arg(help_heading = "Camera",
        long,
        allow_hyphen_values = true,
        value_parser = Named::<ViewAxis>::new(),
        conflicts_with_all = ["azimuth", "elevation", "ortho", "fov"]
    )]
    pub view: Option<ViewAxis>,
    /// Place the eye here (world mm in the volume's box, which spans [0, dims·spacing]),
    /// instead of the orbit; it looks at --focal-point.
    #[arg(help_heading = "Camera", long, value_parser = parse_f64x3, allow_hyphen_values = true,
          conflicts_with_all = ["azimuth", "elevation", "view"])]
    pub camera_position: Option<[f64; 3]>,
    /// The point looked at (world mm; default: the centre of what is framed).
    #[arg(help_heading = "Camera", long, value_parser = parse_f64x3, allow_hyphen_values = true, conflicts_with = "view")]
    pub focal_point: Option<[f64; 3]>,
    /// The direction that is up in the image (default 0,0,1).
    #[arg(help_heading = "Camera", long, value_parser = parse_f64x3, allow_hyphen_values = true, conflicts_with = "view")]
    pub up: Option<[f64; 3]>,
    /// Degrees to turn the camera about its view direction.
    #[arg(help_heading = "Camera", long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = finite_f64)]
    pub roll: f64,
    /// Show only the box X0,X1,Y0,Y1,Z0,Z1 (world mm in [0, dims·spacing]), as VTK's cropping.
    #[arg(help_heading = "Camera", long, value_parser = parse_crop, allow_hyphen_values = true)]
    pub crop: Option<[[f64; 3]; 2]>,
    /// MIP, MinIP, average: only a slab MM thick across the view, through the point looked at.
    #[arg(help_heading = "Camera", long, value_parser = finite_f64)]
    pub slab: Option<f64>,
    /// What the camera frames: the visible content (default) or the whole box.
    #[arg(help_heading = "Camera", long, value_enum, default_value = "content")]
    pub fit: Fit,
    /// Background R,G,B in [0, 1] for PNG output.
    #[arg(help_heading = "Output", long, default_value = "0,0,0", value_parser = parse_f64x3)]
    pub background: [f64; 3],
    /// Composite stops at this accumulated opacity; 1 disables early termination.
    #[arg(help_heading = "Quality", long, default_value_t = crate::render::DEFAULT_EARLY_EXIT, value_parser = finite_f64)]
    pub early_exit: f64,
    /// Empty-space skipping over a min/max brick map (never moves a sample).
    #[arg(help_heading = "Performance", long, value_enum, default_value = "auto")]
    pub skip: Skip,
    /// Gradient opacity (composite): opacity × a ramp from 0 at LO to 1 at HI of |∇v| (data units per world unit).
    #[arg(help_heading = "Transfer function", long, value_parser = parse_f64x2)]
    pub gradient_opacity: Option<[f64; 2]>,
    /// Jitter each pixel's sample phase from a hash of SEED (wood-grain rings become noise).
    #[arg(help_heading = "Quality", long)]
    pub jitter: Option<u32>,
    /// Composite front to back ("under", early termination) or back to front ("over").
    #[arg(help_heading = "Quality", long, default_value = "under", value_parser = Named::<Compositing>::new())]
    pub compositing: Compositing,
    /// Composite classification: after interpolation (post), of voxels before it (pre),
    /// or pre-integrated segments between samples (preint). Default: post, preint with
    /// the head preset (its thin bands would alias into rings).
    #[arg(help_heading = "Transfer function", long, value_parser = Named::<Classification>::new())]
    pub classification: Option<Classification>,
    /// Where samples lie: every step along each ray, on planes facing the viewer
    /// (view-slices), or on the volume's axis planes (object-slices, 2D-texture slicing).
    #[arg(help_heading = "Quality", long, default_value = "ray", value_parser = Named::<Sampling>::new())]
    pub sampling: Sampling,
    /// MIP, MinIP, average, distance, iso: sample every step (sampled), integrate each
    /// trilinear cell the ray crosses in closed form (exact: no step, no sampling error),
    /// or each voxel box, the nearest-neighbour field (voxels: Siddon's DRR).
    #[arg(help_heading = "Quality", long, default_value = "sampled", value_parser = Named::<Integration>::new())]
    pub integration: Integration,
    /// Entries of the baked TF table (more follow its knots more closely; at most 65536).
    #[arg(help_heading = "Transfer function", long, default_value_t = TableSizes::DEFAULT.tf)]
    pub tf_entries: u32,
    /// Entries per axis of the pre-integration table (--classification preint; at most 4096).
    #[arg(help_heading = "Transfer function", long, default_value_t = TableSizes::DEFAULT.preint)]
    pub preint_entries: u32,
    /// A 2D transfer function over (value, gradient magnitude) for composite, replacing --tf:
    /// JSON bands, or JSON naming a PNG with its value and gradient ranges.
    #[arg(help_heading = "Transfer function", long)]
    pub tf2d: Option<PathBuf>,
    /// Composite gradients: the precomputed RGBA16F texture (8 bytes/voxel and a pass),
    /// central differences at each sample (6 more fetches, no memory), or the texture
    /// in RGBA32F (16 bytes/voxel: exact values and gradients).
    #[arg(help_heading = "Quality", long, default_value = "texture", value_parser = Named::<Gradients>::new())]
    pub gradients: Gradients,
    /// Volumetric shadows (composite): a march toward the light per sample (ray, slow),
    /// or a precomputed transmittance volume (volume, 4 bytes per voxel).
    #[arg(help_heading = "Quality", long, default_value = "off", value_parser = Named::<Shadows>::new())]
    pub shadows: Shadows,
    /// Bisection steps refining iso/distance hits (0: the first sample inside);
    /// default: enough for 1e-4 voxel.
    #[arg(help_heading = "Quality", long)]
    pub refine: Option<u32>,
    /// Skipping bricks: B (4, 8 or 16) voxels along the finest axis, near cubic
    /// in world units along the others; or explicit edges X,Y,Z (1 to 64 voxels).
    #[arg(help_heading = "Performance", long, default_value = "8", value_parser = parse_brick)]
    pub brick: Brick,
    /// Enable the Khronos validation layer; any message fails the run.
    #[arg(help_heading = "Performance", long)]
    pub validate: bool,
    /// No notes (defaults chosen) and no summary line on stderr; warnings stay.
    #[arg(help_heading = "Output", long, short)]
    pub quiet: bool,
    /// Device index or name fragment (see `voxray devices`).
    #[arg(help_heading = "Performance", long)]
    pub device: Option<String>,
    /// Render a phantom instead of a file (default without VOLUME: head).
    #[arg(help_heading = "Input", long, value_parser = Named::<Phantom>::new())]
    pub phantom: Option<Phantom>,
    /// Phantom edge length in voxels.
    #[arg(help_heading = "Input", long)]
    pub phantom_size: Option<u32>,
    /// Box-filter the volume by N along each axis before upload (for volumes over the device's limits).
    #[arg(help_heading = "Input", long, default_value_t = 1)]
    pub downsample: u32,
    /// Texel format on the device. Default: r32f unless it and a gradient texture would not fit.
    #[arg(help_heading = "Performance", long, value_parser = Named::<TexelFormat>::new())]
    pub format: Option<TexelFormat>,
    #[command(flatten)]
    pub read: ReadArgs,
}
