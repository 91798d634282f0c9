//! A renderer holding one piece of a volume rendered in pieces
//! (render::bricked): made for its first piece, handed the next in turn.

use super::{Renderer, ValueTexture, VoxelBuffer};
use crate::error::Result;
use crate::render::bricked::Piece;
use crate::render::gpu::Gpu;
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
        self.shadow.forget();
        self.value = ValueTexture::upload(&self.device, texels, Some(format), norm)?;
        self.piece = Some(piece);
        Ok(())
    }
}
