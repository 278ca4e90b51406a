//! ASCII PLY and OBJ writers for surface meshes and particles.

use super::SurfaceMesh;
use glam::Vec3;
use std::io::{self, Write};

/// Writes `mesh` as ASCII PLY (positions, normals, triangles).
pub fn write_ply(mesh: &SurfaceMesh, mut w: impl Write) -> io::Result<()> {
    writeln!(w, "ply\nformat ascii 1.0\ncomment cascata water surface")?;
    writeln!(w, "element vertex {}", mesh.positions.len())?;
    writeln!(w, "property float x\nproperty float y\nproperty float z")?;
    writeln!(w, "property float nx\nproperty float ny\nproperty float nz")?;
    writeln!(w, "element face {}", mesh.triangles())?;
    writeln!(w, "property list uchar int vertex_indices\nend_header")?;
    for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
        writeln!(w, "{} {} {} {} {} {}", p.x, p.y, p.z, n.x, n.y, n.z)?;
    }
    for t in mesh.indices.chunks_exact(3) {
        writeln!(w, "3 {} {} {}", t[0], t[1], t[2])?;
    }
    Ok(())
}

/// Writes `mesh` as OBJ (1-based indices, `f v//vn`).
pub fn write_obj(mesh: &SurfaceMesh, mut w: impl Write) -> io::Result<()> {
    writeln!(w, "# cascata water surface")?;
    for p in &mesh.positions {
        writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
    }
    for n in &mesh.normals {
        writeln!(w, "vn {} {} {}", n.x, n.y, n.z)?;
    }
    for t in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [t[0] + 1, t[1] + 1, t[2] + 1];
        writeln!(w, "f {a}//{a} {b}//{b} {c}//{c}")?;
    }
    Ok(())
}

/// Writes particle positions (and velocities) as an ASCII PLY point cloud.
pub fn write_particles_ply(
    positions: &[Vec3],
    velocities: &[Vec3],
    mut w: impl Write,
) -> io::Result<()> {
    writeln!(w, "ply\nformat ascii 1.0\ncomment cascata particles")?;
    writeln!(w, "element vertex {}", positions.len())?;
    writeln!(w, "property float x\nproperty float y\nproperty float z")?;
    writeln!(
        w,
        "property float vx\nproperty float vy\nproperty float vz\nend_header"
    )?;
    for (i, p) in positions.iter().enumerate() {
        let v = velocities.get(i).copied().unwrap_or(Vec3::ZERO);
        writeln!(w, "{} {} {} {} {} {}", p.x, p.y, p.z, v.x, v.y, v.z)?;
    }
    Ok(())
}
