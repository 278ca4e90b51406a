//! Solid triangle meshes for the renderer.

use crate::error::{CascataError, Result};
use crate::heightmap::{ShapeMesh, tessellate};
use glam::Vec3;
use rapier3d::prelude::{Collider, ColliderHandle, ColliderSet};

/// A flat-shaded solid with one colour.
#[derive(Debug, Clone, PartialEq)]
pub struct SolidMesh {
    /// Vertex positions (m).
    pub positions: Vec<Vec3>,
    /// Vertex normals.
    pub normals: Vec<Vec3>,
    /// Triangles.
    pub indices: Vec<u32>,
    /// Linear RGBA.
    pub color: [f32; 4],
}

impl SolidMesh {
    /// An axis-aligned box.
    pub fn cuboid(min: Vec3, max: Vec3, color: [f32; 4]) -> Self {
        let mut m = Self {
            positions: Vec::new(),
            normals: Vec::new(),
            indices: Vec::new(),
            color,
        };
        for axis in 0..3 {
            for side in [0.0f32, 1.0] {
                let mut n = Vec3::ZERO;
                n[axis] = if side > 0.0 { 1.0 } else { -1.0 };
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                let base = m.positions.len() as u32;
                for (a, b) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
                    let mut p = Vec3::ZERO;
                    p[axis] = side;
                    p[u] = a;
                    p[v] = b;
                    m.positions.push(min + (max - min) * p);
                    m.normals.push(n);
                }
                m.indices
                    .extend([base, base + 1, base + 2, base, base + 2, base + 3]);
            }
        }
        m
    }

    /// The collider's shape where it is now (world frame), as the heightmap rasterizer sees
    /// it ([`crate::heightmap::tessellate`]: curved shapes 64 x 32). A shape without volume
    /// (segment, polyline) or a custom one gives [`CascataError::Unsupported`].
    pub fn from_collider(collider: &Collider, color: [f32; 4]) -> Result<Self> {
        let mut soup = ShapeMesh::default();
        tessellate(collider.shape(), collider.position(), &mut soup).map_err(|what| {
            CascataError::Unsupported {
                what,
                by: "SolidMesh::from_collider",
            }
        })?;
        Ok(Self {
            indices: (0..soup.positions.len() as u32).collect(),
            positions: soup.positions,
            normals: soup.normals,
            color,
        })
    }

    /// Every collider of `colliders` with a volume, coloured by `color(handle, collider)`:
    /// the rapier world the water sees, for the renderer. Colliders without a volume are left
    /// out.
    pub fn from_colliders(
        colliders: &ColliderSet,
        mut color: impl FnMut(ColliderHandle, &Collider) -> [f32; 4],
    ) -> Vec<Self> {
        colliders
            .iter()
            .filter_map(|(h, c)| Self::from_collider(c, color(h, c)).ok())
            .collect()
    }

    /// Interleaved position, normal, colour (10 floats a vertex).
    pub(crate) fn vertex_data(&self) -> impl Iterator<Item = f32> + '_ {
        self.positions
            .iter()
            .zip(&self.normals)
            .flat_map(move |(p, n)| {
                [
                    p.x,
                    p.y,
                    p.z,
                    n.x,
                    n.y,
                    n.z,
                    self.color[0],
                    self.color[1],
                    self.color[2],
                    self.color[3],
                ]
            })
    }
}
