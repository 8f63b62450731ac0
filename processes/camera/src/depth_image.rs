//! A rendered depth image with per-pixel segmentation.

use shared_types::messages::Point3f;

use crate::pinhole_camera::PinholeCamera;

/// Depth (m, along the optical axis) and segmentation id per pixel, row-major from the top-left.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    width_px: usize,
    height_px: usize,
    depth_m: Vec<f32>,
    body_id: Vec<u32>,
}

impl DepthImage {
    /// Segmentation id of a pixel where nothing was hit within the depth range.
    pub const NO_BODY: u32 = u32::MAX;

    /// An image where every pixel sees nothing.
    pub fn empty(width_px: usize, height_px: usize) -> DepthImage {
        DepthImage {
            width_px,
            height_px,
            depth_m: vec![0.0; width_px * height_px],
            body_id: vec![Self::NO_BODY; width_px * height_px],
        }
    }

    /// Image width (px).
    pub fn width_px(&self) -> usize {
        self.width_px
    }

    /// Image height (px).
    pub fn height_px(&self) -> usize {
        self.height_px
    }

    /// Depth per pixel (m); 0 where nothing was hit.
    pub fn depths(&self) -> &[f32] {
        &self.depth_m
    }

    /// Segmentation id per pixel; [`DepthImage::NO_BODY`] where nothing was hit.
    pub fn body_ids(&self) -> &[u32] {
        &self.body_id
    }

    /// Depth and body id at pixel `(u, v)`, `None` where nothing was hit or outside the image.
    pub fn at(&self, u: usize, v: usize) -> Option<(f32, u32)> {
        if u >= self.width_px || v >= self.height_px {
            return None;
        }
        let i = v * self.width_px + u;
        (self.body_id[i] != Self::NO_BODY).then(|| (self.depth_m[i], self.body_id[i]))
    }

    /// Pixels that see body `id`.
    pub fn count(&self, id: u32) -> usize {
        self.body_id.iter().filter(|b| **b == id).count()
    }

    /// Back-projects the pixels that see body `id` into world points (row-major order).
    pub fn points_of(&self, camera: &PinholeCamera, id: u32) -> Vec<Point3f> {
        let origin = camera.origin_f32();
        let mut out = Vec::new();
        for v in 0..self.height_px {
            for u in 0..self.width_px {
                let i = v * self.width_px + u;
                if self.body_id[i] == id {
                    let (dir, cos) = camera.pixel_dir(u, v);
                    let p = origin + dir * (self.depth_m[i] / cos);
                    out.push(Point3f::from(p.to_array()));
                }
            }
        }
        out
    }

    /// Mutable rows of depth and id, for the renderer.
    pub(crate) fn rows_mut(
        &mut self,
    ) -> impl rayon::iter::IndexedParallelIterator<Item = (&mut [f32], &mut [u32])> {
        use rayon::prelude::*;
        let w = self.width_px.max(1);
        self.depth_m
            .par_chunks_mut(w)
            .zip(self.body_id.par_chunks_mut(w))
    }
}
