//! A renderer holding one piece of a volume rendered in pieces
//! (render::bricked): made for its first piece, handed the next in turn.

use super::{Renderer, ValueTexture, VoxelBuffer};
use crate::error::Result;
use crate::render::bricked::Piece;
use crate::render::gpu::Gpu;
use crate::render::passes::bricks::PieceMap;
use crate::render::texels::{Normalization, TexelFormat};
use crate::volume::Volume;

impl Renderer {
    /// A renderer for `piece` of a volume rendered in pieces: `texels` its
    /// voxels (render::bricked), normalised as the whole volume (`norm`).
    pub(crate) fn for_piece(
        gpu: &Gpu,
        (piece, texels): (Piece, &Volume),
        format: TexelFormat,
        norm: Normalization,
    ) -> Result<Renderer> {
        let value = ValueTexture::upload(&gpu.device, texels, Some(format), norm)?;
        Renderer::holding(gpu, value, Some(piece))
    }

    /// Replaces the piece the textures hold (the same format and
    /// normalisation); what was built from the last one goes, the pipelines stay.
    pub(crate) fn load_piece(&mut self, (piece, texels): (Piece, &Volume)) -> Result<()> {
        let (format, norm) = (self.value.format, self.value.norm);
        self.gradient.forget_texture();
        self.bricks.forget_map();
        self.voxels = VoxelBuffer::default();
        // (The pre-integration table is the scene's, not the volume's: kept.)
        self.classify.forget_volume();
        self.shadow.forget();
        // A one-voxel stand-in first, so that two pieces never share the device.
        let none = Volume::new([1; 3], texels.spacing, texels.dtype, vec![0.0])?;
        self.value = ValueTexture::upload(&self.device, &none, Some(format), norm)?;
        self.value = ValueTexture::upload(&self.device, texels, Some(format), norm)?;
        self.piece = Some(piece);
        Ok(())
    }

    /// The brick ranges of this piece's own bricks on a map of `edges` (the
    /// others: [+big, −big]), from the brick pass.
    pub(crate) fn own_ranges(&mut self, edges: [u32; 3]) -> Result<Vec<[f32; 2]>> {
        let piece = self.piece.map(|piece| PieceMap { piece, whole: None });
        let value = (&self.value.image, &self.sampler);
        self.bricks.ensure(&self.device, value, edges, piece)?;
        self.bricks.forget_ranges()
    }

    /// Hands the renderer the whole volume's brick ranges, gathered from
    /// every piece's own, for the occupancy of the pieces that follow.
    pub(crate) fn set_whole_ranges(&mut self, ranges: Option<Vec<[f32; 2]>>) {
        self.whole_ranges = ranges;
        self.bricks.forget_map();
    }
}
