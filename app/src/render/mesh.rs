//! Unit meshes the scene is drawn from: a sphere, a cylinder and a box, with normals.

use bytemuck::{Pod, Zeroable};

/// One mesh vertex.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct Vertex {
    /// Position.
    pub position: [f32; 3],
    /// Unit normal.
    pub normal: [f32; 3],
}

/// Triangle list geometry.
#[derive(Debug, Clone, Default)]
pub struct MeshData {
    /// Vertices.
    pub vertices: Vec<Vertex>,
    /// Triangle indices.
    pub indices: Vec<u32>,
}

/// A sphere of radius 1 at the origin.
pub fn sphere(slices: u32, stacks: u32) -> MeshData {
    let mut m = MeshData::default();
    for i in 0..=stacks {
        let theta = std::f32::consts::PI * i as f32 / stacks as f32;
        for j in 0..=slices {
            let phi = std::f32::consts::TAU * j as f32 / slices as f32;
            let n = [
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            ];
            m.vertices.push(Vertex {
                position: n,
                normal: n,
            });
        }
    }
    let row = slices + 1;
    for i in 0..stacks {
        for j in 0..slices {
            let (a, b) = (i * row + j, (i + 1) * row + j);
            m.indices.extend_from_slice(&[a, a + 1, b, a + 1, b + 1, b]);
        }
    }
    m
}

/// A cylinder of radius 1 along Y from -0.5 to 0.5, with caps.
pub fn cylinder(slices: u32) -> MeshData {
    let mut m = MeshData::default();
    for j in 0..=slices {
        let phi = std::f32::consts::TAU * j as f32 / slices as f32;
        let (x, z) = (phi.cos(), phi.sin());
        m.vertices.push(Vertex {
            position: [x, -0.5, z],
            normal: [x, 0.0, z],
        });
        m.vertices.push(Vertex {
            position: [x, 0.5, z],
            normal: [x, 0.0, z],
        });
    }
    for j in 0..slices {
        let a = 2 * j;
        m.indices
            .extend_from_slice(&[a, a + 1, a + 2, a + 1, a + 3, a + 2]);
    }
    for (y, ny) in [(-0.5f32, -1.0f32), (0.5, 1.0)] {
        let center = m.vertices.len() as u32;
        m.vertices.push(Vertex {
            position: [0.0, y, 0.0],
            normal: [0.0, ny, 0.0],
        });
        for j in 0..=slices {
            let phi = std::f32::consts::TAU * j as f32 / slices as f32;
            m.vertices.push(Vertex {
                position: [phi.cos(), y, phi.sin()],
                normal: [0.0, ny, 0.0],
            });
        }
        for j in 0..slices {
            let (a, b) = (center + 1 + j, center + 2 + j);
            if ny > 0.0 {
                m.indices.extend_from_slice(&[center, b, a]);
            } else {
                m.indices.extend_from_slice(&[center, a, b]);
            }
        }
    }
    m
}

/// A cube with side 1 centred at the origin.
pub fn cube() -> MeshData {
    let mut m = MeshData::default();
    let faces: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
        ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    for (n, u, v) in faces {
        let base = m.vertices.len() as u32;
        for (su, sv) in [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)] {
            let p = [0, 1, 2].map(|k| n[k] * 0.5 + u[k] * su + v[k] * sv);
            m.vertices.push(Vertex {
                position: p,
                normal: n,
            });
        }
        m.indices
            .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outward(m: &MeshData) -> bool {
        m.indices.chunks(3).all(|t| {
            let p = |i: u32| glam::Vec3::from(m.vertices[i as usize].position);
            let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
            let face = (b - a).cross(c - a);
            let n = glam::Vec3::from(m.vertices[t[0] as usize].normal);
            face.length() < 1e-9 || face.dot(n) >= -1e-6
        })
    }

    #[test]
    fn meshes_wind_counter_clockwise_seen_from_outside() {
        assert!(outward(&cube()));
        assert!(outward(&cylinder(16)));
        assert!(outward(&sphere(16, 8)));
        assert_eq!(cube().indices.len(), 36);
    }
}
