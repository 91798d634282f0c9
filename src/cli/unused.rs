//! No silent flags: an option given on the command line that the scene
//! would ignore is refused, naming why, instead of rendering as if it had
//! not been given. (Defaults are never refused: only what the user typed.)

use anyhow::{bail, Result};
use clap::parser::ValueSource;
use clap::ArgMatches;

use super::args::SceneArgs;
use crate::render::{Classification, Mode, Scene, Shadows};

/// The options given on the command line (clap ids: field names).
#[derive(Debug, Default, Clone)]
pub struct Given(Vec<String>);

impl Given {
    /// The options of the subcommand in `matches` that the user typed.
    pub fn of(matches: &ArgMatches) -> Given {
        let sub = matches.subcommand().map_or(matches, |(_, m)| m);
        let ids = sub
            .ids()
            .filter(|id| sub.value_source(id.as_str()) == Some(ValueSource::CommandLine))
            .map(|id| id.as_str().to_string())
            .collect();
        Given(ids)
    }

    pub fn has(&self, id: &str) -> bool {
        self.0.iter().any(|g| g == id)
    }

    /// The same without `id` (an option a caller knows to be used).
    pub fn without(&self, id: &str) -> Given {
        Given(self.0.iter().filter(|g| *g != id).cloned().collect())
    }
}

/// `--name` of a clap id.
fn flag(id: &str) -> String {
    format!("--{}", id.replace('_', "-"))
}

/// Refuses the first given option that `scene` does not use.
pub fn refuse_unused(given: &Given, args: &SceneArgs, scene: &Scene) -> Result<()> {
    let mode = scene.mode.name();
    let composite = scene.mode == Mode::Composite;
    let surface = matches!(scene.mode, Mode::Iso | Mode::Distance);
    let lit_modes = matches!(scene.mode, Mode::Composite | Mode::Iso);
    // Shadows dim unshaded composite too: its ambient share and the light's
    // direction matter there.
    let lit = scene.shaded() || (composite && scene.shadows != Shadows::Off);
    let composite_only = format!("only composite uses it, not --mode {mode}");
    let white_iso = scene.mode == Mode::Iso && args.tf.is_none();
    let white = "an iso surface is white unless --tf colours it".to_string();
    let rules: &[(&str, bool, String)] = &[
        ("window", !white_iso, white.clone()),
        ("level", !white_iso, white),
        ("iso", surface, format!("only --mode iso and distance use it, not {mode}")),
        ("refine", surface, format!("only --mode iso and distance use it, not {mode}")),
        ("gradient_opacity", composite, composite_only.clone()),
        ("compositing", composite, composite_only.clone()),
        ("classification", composite, composite_only.clone()),
        ("shadows", composite, composite_only.clone()),
        ("tf2d", composite, composite_only.clone()),
        ("early_exit", composite, composite_only),
        ("shading", lit_modes, format!("only composite and iso are lit, not --mode {mode}")),
        ("ambient", lit, unlit(scene)),
        ("diffuse", scene.shaded(), unlit(scene)),
        ("specular", scene.shaded(), unlit(scene)),
        ("shininess", scene.shaded(), unlit(scene)),
        ("gradients", scene.needs_gradients(), "this scene samples no gradients (composite with shading, gradient opacity or --tf2d does)".into()),
        ("tf", args.tf2d.is_none(), "--tf2d classifies instead".into()),
        ("tf_entries", args.tf2d.is_none(), "--tf2d classifies instead".into()),
        ("preint_entries", scene.classification == Classification::Preint, "only --classification preint uses it".into()),
        ("step", !scene.integration.closed_form(), format!("--integration {} has no step: it integrates in closed form", scene.integration.name())),
        ("phantom_size", args.volume.is_none(), "it sizes a phantom, and a VOLUME is given".into()),
    ];
    if args.tolerance.is_some() {
        let chosen = ["step", "classification", "early_exit", "integration"];
        if let Some(id) = chosen.into_iter().find(|id| given.has(id)) {
            bail!("{} has no effect here: --tolerance chooses it", flag(id));
        }
    }
    for &(id, used, ref why) in rules {
        if given.has(id) && !used {
            bail!("{} has no effect here: {why}", flag(id));
        }
    }
    if given.has("light") && !lit {
        bail!("--light has no effect here: {}", unlit(scene));
    }
    if given.has("fov") && args.ortho {
        bail!("--fov has no effect here: it is the perspective camera's, and --ortho is given");
    }
    Ok(())
}

fn unlit(scene: &Scene) -> String {
    if matches!(scene.mode, Mode::Composite | Mode::Iso) {
        "--shading is off".into()
    } else {
        format!("--mode {} is not lit", scene.mode.name())
    }
}
