//! What the march binds: the renderer's textures and buffers for a scene,
//! with stand-ins where the scene reads none.

use super::Renderer;
use crate::render::passes::march::{self, MarchParams, Targets};
use crate::render::scene::Scene;
use crate::vk::Sampled;

impl Renderer {
    /// The march's bindings. What a scene does not read is bound to a
    /// stand-in of the right kind its pipeline never touches: the value
    /// texture for images, the row counters for buffers, one texel for the
    /// texel buffer.
    pub(super) fn march_inputs<'a>(
        &'a self,
        scene: &Scene,
        targets: &'a Targets,
        params: &MarchParams,
    ) -> march::Inputs<'a> {
        let value = &self.value.image;
        let sampler = &self.sampler;
        let stand_in = Sampled::read_only(value, sampler);
        let gradient = self
            .scene_gradient(scene)
            .map_or(stand_in, |g| Sampled::general(g, sampler));
        let output = self.classify.output().map(|(image, layout)| Sampled {
            image,
            sampler,
            layout,
        });
        // Pre-classified voxels are a volume; a segment or 2D TF table, layers.
        let table_stand_in = Sampled::read_only(&self.table_stand_in, sampler);
        let (classified, table) = match output {
            Some(o) if o.image.desc.arrayed => (stand_in, o),
            Some(o) => (o, table_stand_in),
            None => (stand_in, table_stand_in),
        };
        let shadow = self
            .shadow
            .volume()
            .map_or(stand_in, |v| Sampled::general(v, sampler));
        let bricks = self.bricks.map().filter(|_| scene.skips());
        march::Inputs {
            value,
            sampler,
            gradient,
            lut: &self.frame.table.image,
            targets,
            params: &self.frame.params,
            ranges: bricks.map_or(&targets.counters, |b| &b.ranges),
            occupancy: bricks
                .and_then(|b| b.occupancy_buffer())
                .unwrap_or(&targets.counters),
            classified,
            shadow,
            voxels: self.scene_voxels(scene).unwrap_or(&self.texel_stand_in),
            table,
            pixels: params.piece.map_or([params.width, params.height], |q| {
                [q.pixels[2], q.pixels[3]]
            }),
        }
    }

    /// The voxel buffer, when this scene reads it (exact integration).
    pub(super) fn scene_voxels(&self, scene: &Scene) -> Option<&crate::vk::TexelBuffer> {
        self.voxels
            .texels()
            .filter(|_| scene.integration.closed_form())
    }

    /// The gradient texture, when this scene reads it.
    pub(super) fn scene_gradient(&self, scene: &Scene) -> Option<&crate::vk::Image> {
        self.gradient
            .texture()
            .filter(|_| scene.needs_gradient_texture())
    }
}
