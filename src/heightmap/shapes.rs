//! Triangle meshes of parry shapes, in the shape's local frame, for the heightmap rasterizer.
//! Exact for polytopes; curved shapes are tessellated finely enough (64 x 32) that heights are
//! within about 1.2e-3 of the radius and facet normals within 3 degrees. parry has no
//! tessellation of the round variants: they are built as the convex hull of support points
//! `inner.support(d) + r d` over a sphere of directions that includes the local axes, so their
//! flat faces are exact; capsules likewise (a segment with a radius).

use glam::Vec3;
use rapier3d::parry::shape::{Shape, SupportMap, TypedShape};
use rapier3d::parry::transformation::convex_hull;

/// Flat-shaded triangle soup: three vertices per triangle, each with the face normal.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ShapeMesh {
    /// Vertex positions in the shape's (collider's) frame (m).
    pub positions: Vec<Vec3>,
    /// Face normal of each vertex's triangle.
    pub normals: Vec<Vec3>,
}

impl ShapeMesh {
    fn push_indexed(&mut self, v: &[Vec3], tris: &[[u32; 3]], pose: &rapier3d::math::Pose) {
        for t in tris {
            let [a, b, c] = t.map(|i| *pose * v[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            if n == Vec3::ZERO {
                continue;
            }
            self.positions.extend([a, b, c]);
            self.normals.extend([n, n, n]);
        }
    }

    /// Triangle count.
    pub fn triangles(&self) -> usize {
        self.positions.len() / 3
    }
}

const THETA: u32 = 64;
const PHI: u32 = 32;
/// Half-size of the quad standing for a half-space (m), around the shape origin.
pub const HALF_SPACE_EXTENT: f32 = 1.0e3;

/// Directions on a UV sphere with poles on +-Y and equator points on +-X and +-Z, twice as
/// fine as the other tessellations (hull facets of a UV grid are split diagonally).
fn sphere_directions() -> Vec<Vec3> {
    let (theta, phis) = (2 * THETA, 2 * PHI);
    let mut d = vec![Vec3::Y, Vec3::NEG_Y];
    for i in 1..phis {
        let phi = std::f32::consts::PI * i as f32 / phis as f32;
        for j in 0..theta {
            let th = std::f32::consts::TAU * j as f32 / theta as f32;
            d.push(Vec3::new(
                phi.sin() * th.cos(),
                phi.cos(),
                phi.sin() * th.sin(),
            ));
        }
    }
    d
}

fn round_mesh<S: SupportMap>(
    inner: &S,
    radius: f32,
    out: &mut ShapeMesh,
    pose: &rapier3d::math::Pose,
) {
    let pts: Vec<Vec3> = sphere_directions()
        .into_iter()
        .map(|d| inner.local_support_point(d) + d * radius)
        .collect();
    let (v, t) = convex_hull(&pts);
    out.push_indexed(&v, &t, pose);
}

/// Appends the triangles of `shape` placed at `pose` (relative to the collider). Returns the
/// name of a shape type it cannot tessellate (no volume, or custom) instead of panicking.
pub fn tessellate(
    shape: &dyn Shape,
    pose: &rapier3d::math::Pose,
    out: &mut ShapeMesh,
) -> Result<(), &'static str> {
    match shape.as_typed_shape() {
        TypedShape::Ball(s) => {
            let (v, t) = s.to_trimesh(THETA, PHI);
            out.push_indexed(&v, &t, pose);
        }
        TypedShape::Cuboid(s) => {
            let (v, t) = s.to_trimesh();
            out.push_indexed(&v, &t, pose);
        }
        TypedShape::Capsule(s) => round_mesh(&s.segment, s.radius, out, pose),
        TypedShape::Cylinder(s) => {
            let (v, t) = s.to_trimesh(THETA);
            out.push_indexed(&v, &t, pose);
        }
        TypedShape::Cone(s) => {
            let (v, t) = s.to_trimesh(THETA);
            out.push_indexed(&v, &t, pose);
        }
        TypedShape::ConvexPolyhedron(s) => {
            let (v, t) = s.to_trimesh();
            out.push_indexed(&v, &t, pose);
        }
        TypedShape::Triangle(s) => out.push_indexed(&[s.a, s.b, s.c], &[[0, 1, 2]], pose),
        TypedShape::TriMesh(s) => out.push_indexed(s.vertices(), s.indices(), pose),
        TypedShape::HeightField(s) => {
            let (v, t) = s.to_trimesh();
            out.push_indexed(&v, &t, pose);
        }
        TypedShape::Voxels(s) => {
            let (v, t) = s.to_trimesh();
            out.push_indexed(&v, &t, pose);
        }
        TypedShape::HalfSpace(s) => {
            // A large quad in the boundary plane; solid below it (along -normal).
            let n = s.normal;
            let u = n.any_orthonormal_vector() * HALF_SPACE_EXTENT;
            let w = n.cross(u);
            let v = [-u - w, u - w, u + w, -u + w];
            out.push_indexed(&v, &[[0, 1, 2], [0, 2, 3]], pose);
        }
        TypedShape::RoundCuboid(s) => round_mesh(&s.inner_shape, s.border_radius, out, pose),
        TypedShape::RoundCylinder(s) => round_mesh(&s.inner_shape, s.border_radius, out, pose),
        TypedShape::RoundCone(s) => round_mesh(&s.inner_shape, s.border_radius, out, pose),
        TypedShape::RoundConvexPolyhedron(s) => {
            round_mesh(&s.inner_shape, s.border_radius, out, pose)
        }
        TypedShape::RoundTriangle(s) => round_mesh(&s.inner_shape, s.border_radius, out, pose),
        TypedShape::Compound(s) => {
            for (p, child) in s.shapes() {
                tessellate(&**child, &(*pose * *p), out)?;
            }
        }
        TypedShape::Segment(_) => return Err("segment (no volume)"),
        TypedShape::Polyline(_) => return Err("polyline (no volume)"),
        TypedShape::Custom(_) => return Err("custom shape"),
    }
    Ok(())
}
