//! The command line's options for a program that hosts voxray (the Python
//! package): scene options spelt as on the command line, parsed, checked
//! and resolved by the same code as `voxray render`, so a keyword means
//! exactly what its flag means.

use anyhow::{anyhow, Result};
use clap::{ArgAction, CommandFactory, FromArgMatches, Parser};

use super::args::SceneArgs;
use super::prepare::{self, read_volume};
use super::Given;
use crate::render::Camera;
use crate::volume::Volume;

/// The scene options alone: no subcommand, no output.
#[derive(Parser, Debug)]
#[command(
    name = "voxray",
    no_binary_name = true,
    disable_help_flag = true,
    disable_version_flag = true
)]
struct SceneOnly {
    #[command(flatten)]
    scene: SceneArgs,
}

/// A command-line error in one line: clap's message and hints, without the
/// blank lines, the `error: ` prefix and the `--help` tip.
pub fn one_line(e: &clap::Error) -> String {
    message_of(e, false)
}

/// `one_line`, less the usage line when the caller is no command line.
fn message_of(e: &clap::Error, hosted: bool) -> String {
    let text = e.render().to_string();
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("For more information"))
        .filter(|l| !(hosted && l.starts_with("Usage:")))
        .collect();
    let line = lines.join(" ");
    line.strip_prefix("error: ").unwrap_or(&line).to_string()
}

/// Parses scene options as the command line spells them
/// (`["--mode", "mip", "--size", "256x256"]`; a volume path may lead).
pub fn parse_scene<S: AsRef<str>>(tokens: &[S]) -> Result<(SceneArgs, Given)> {
    let tokens = tokens.iter().map(|t| t.as_ref().to_string());
    let matches = SceneOnly::command()
        .try_get_matches_from(tokens)
        .map_err(|e| anyhow!(message_of(&e, true)))?;
    let scene = SceneOnly::from_arg_matches(&matches)
        .map_err(|e| anyhow!(message_of(&e, true)))?
        .scene;
    Ok((scene, Given::of(&matches)))
}

/// An option a host can pass: its clap id (the flag less `--`, `_` for
/// `-`) and whether it is a switch that takes no value (`--ortho`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SceneOption {
    pub id: String,
    pub switch: bool,
}

/// Every scene option but the positional volume.
pub fn scene_options() -> Vec<SceneOption> {
    SceneOnly::command()
        .get_arguments()
        .filter(|a| a.get_long().is_some())
        .map(|a| SceneOption {
            id: a.get_id().as_str().to_string(),
            switch: matches!(a.get_action(), ArgAction::SetTrue),
        })
        .collect()
}

/// Reads the volume `args` names with its read options (`--dims`,
/// `--dtype`, …, `--downsample`), bounded by the host's memory.
pub fn load(args: &SceneArgs) -> Result<Volume> {
    let Some(path) = &args.volume else {
        return Err(anyhow!("no volume file given"));
    };
    let host_voxels = crate::input::available_memory().map_or(u64::MAX, |bytes| {
        bytes / crate::volume::HOST_BYTES_PER_VOXEL
    });
    let limit = crate::volume::SizeLimit {
        host_voxels,
        ..crate::volume::SizeLimit::downsample(args.downsample)
    };
    Ok(read_volume(path, &args.read, Some(limit))?.downsample(args.downsample)?)
}

/// A camera as `--stats` records it.
pub fn camera_json(camera: &Camera, args: &SceneArgs) -> serde_json::Value {
    prepare::camera_json(camera, args.fit)
}

/// The camera and image size `args` ask for, framing `target` (the box a
/// resolved scene frames: [`super::resolve::Resolved`]'s camera target) of a
/// volume whose box is `extent`.
pub fn frame(
    args: &SceneArgs,
    target: Option<[[f64; 3]; 2]>,
    extent: [f64; 3],
) -> Result<(Camera, (u32, u32))> {
    let camera = Camera {
        target,
        ..super::resolve::camera(args)?
    };
    let size = super::resolve::image_size(args, &camera, extent);
    Ok((camera, size))
}
