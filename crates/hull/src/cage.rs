//! The deformation cage and the layout of the design vector.
//!
//! The cage is a closed triangulated tube around the rest ellipsoid: [`STATIONS`] rings of
//! [`RING`] vertices (an octagon in the y-z plane, vertex 0 on top, numbered towards +y) plus a
//! nose apex (-x) and a tail apex (+x). Its triangulation is mirror-symmetric about the x-z plane,
//! so mean value coordinates are too.
//!
//! # Design vector, layout version 1
//! The design vector holds the handles' offsets from their rest positions in metres, one half
//! of the cage only; the other half is mirrored (y negated). Per station `s0..s6` (nose to tail):
//! `top.dx, top.dz` (on the symmetry plane, so no y), then `r1, r2, r3` (ring vertices at 45, 90
//! and 135 degrees from the top towards +y) with `dx, dy, dz` each, then `bottom.dx, bottom.dz`:
//! 13 numbers. After the seven stations: `nose.dx, nose.dz, tail.dx, tail.dz`. 95 in all.
//! [`param_names`] spells them out.

use crate::mesh::{TriMesh, Vec3};

/// Version of the design-vector layout; every design file and share link carries it.
pub const LAYOUT_VERSION: u32 = 1;
/// Rings of the cage along the body.
pub const STATIONS: usize = 7;
/// Vertices per ring.
pub const RING: usize = 8;
/// Number of cage vertices (handles).
pub const HANDLES: usize = STATIONS * RING + 2;
/// Length of the design vector.
pub const PARAMS: usize = STATIONS * (2 + 3 * 3 + 2) + 4;

/// One scalar of the design vector: which handle moves along which axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slot {
    /// The handle that moves.
    pub handle: usize,
    /// 0, 1 or 2 for x, y, z.
    pub axis: usize,
}

/// The cage around a rest shape.
#[derive(Clone, Debug)]
pub struct Cage {
    /// Rest positions of the handles.
    pub rest: Vec<Vec3>,
    /// Closed, outward-oriented triangulation of the handles.
    pub triangles: Vec<[u32; 3]>,
    /// For each handle, its mirror image in y (itself on the plane).
    pub mirror: Vec<usize>,
    /// What each design-vector entry moves.
    pub slots: Vec<Slot>,
}

/// Index of ring vertex `j` at station `s`.
pub fn ring_handle(s: usize, j: usize) -> usize {
    s * RING + j % RING
}
/// Index of the nose apex.
pub const NOSE: usize = STATIONS * RING;
/// Index of the tail apex.
pub const TAIL: usize = STATIONS * RING + 1;

impl Cage {
    /// A cage around an ellipsoid of the given extents (m), with a margin so every rest vertex
    /// lies strictly inside.
    pub fn around(length: f64, width: f64, height: f64) -> Cage {
        let half = length / 2.0;
        // The octagon's inradius must clear the ellipse; 1.3x leaves room.
        let grow = 1.3 / (std::f64::consts::PI / RING as f64).cos();
        let (ry, rz) = (grow * width / 2.0, grow * height / 2.0);
        let mut rest = Vec::with_capacity(HANDLES);
        for s in 0..STATIONS {
            let x = -half + length * s as f64 / (STATIONS - 1) as f64;
            for j in 0..RING {
                let k = if j > RING / 2 { RING - j } else { j };
                let phi = 2.0 * std::f64::consts::PI * k as f64 / RING as f64;
                let sign = if j > RING / 2 { -1.0 } else { 1.0 };
                rest.push([x as f32, (sign * ry * phi.sin()) as f32, (rz * phi.cos()) as f32]);
            }
        }
        rest.push([(-1.2 * half) as f32, 0.0, 0.0]);
        rest.push([(1.2 * half) as f32, 0.0, 0.0]);

        let mut triangles = Vec::new();
        let at = |s: usize, j: usize| ring_handle(s, j) as u32;
        for j in 0..RING {
            triangles.push([at(0, j), at(0, j + 1), NOSE as u32]);
            triangles.push([at(STATIONS - 1, j), TAIL as u32, at(STATIONS - 1, j + 1)]);
            for s in 0..STATIONS - 1 {
                // Diagonals mirror each other across the x-z plane.
                if j < RING / 2 {
                    triangles.push([at(s, j), at(s + 1, j), at(s + 1, j + 1)]);
                    triangles.push([at(s, j), at(s + 1, j + 1), at(s, j + 1)]);
                } else {
                    triangles.push([at(s, j), at(s + 1, j), at(s, j + 1)]);
                    triangles.push([at(s + 1, j), at(s + 1, j + 1), at(s, j + 1)]);
                }
            }
        }
        let mirror = (0..HANDLES).map(|h| if h >= NOSE { h } else { ring_handle(h / RING, RING - h % RING) }).collect();
        let mut slots = Vec::with_capacity(PARAMS);
        let plane = |slots: &mut Vec<Slot>, handle| {
            slots.push(Slot { handle, axis: 0 });
            slots.push(Slot { handle, axis: 2 });
        };
        for s in 0..STATIONS {
            plane(&mut slots, ring_handle(s, 0));
            for j in 1..RING / 2 {
                for axis in 0..3 {
                    slots.push(Slot { handle: ring_handle(s, j), axis });
                }
            }
            plane(&mut slots, ring_handle(s, RING / 2));
        }
        plane(&mut slots, NOSE);
        plane(&mut slots, TAIL);
        debug_assert_eq!(slots.len(), PARAMS);
        Cage { rest, triangles, mirror, slots }
    }

    /// Handle positions for a design vector: rest plus offsets, mirrored.
    pub fn handles(&self, params: &[f64]) -> Vec<Vec3> {
        let offsets = self.offsets(params);
        self.rest.iter().zip(&offsets).map(|(r, o)| [r[0] + o[0], r[1] + o[1], r[2] + o[2]]).collect()
    }

    /// Per-handle offsets for a design vector (mirror half filled in).
    pub fn offsets(&self, params: &[f64]) -> Vec<Vec3> {
        let mut off = vec![[0.0f32; 3]; self.rest.len()];
        for (slot, &p) in self.slots.iter().zip(params) {
            off[slot.handle][slot.axis] = p as f32;
            let m = self.mirror[slot.handle];
            if m != slot.handle {
                off[m][slot.axis] = if slot.axis == 1 { -p as f32 } else { p as f32 };
            }
        }
        off
    }

    /// The design vector that moves the handles to `targets` (the symmetric part; an
    /// asymmetric target is averaged with its mirror image).
    pub fn params_for_handles(&self, targets: &[Vec3]) -> Vec<f64> {
        self.slots
            .iter()
            .map(|s| {
                let h = s.handle;
                let m = self.mirror[h];
                let sign = if s.axis == 1 { -1.0 } else { 1.0 };
                let own = (targets[h][s.axis] - self.rest[h][s.axis]) as f64;
                let mir = sign * (targets[m][s.axis] - self.rest[m][s.axis]) as f64;
                0.5 * (own + mir)
            })
            .collect()
    }

    /// The cage as a mesh (for drawing and for the inside test).
    pub fn mesh(&self, params: &[f64]) -> TriMesh {
        TriMesh { positions: self.handles(params), triangles: self.triangles.clone() }
    }
}

/// Human-readable names of the design-vector entries, e.g. `s3.r2.dy`.
pub fn param_names() -> Vec<String> {
    let axis = ["dx", "dy", "dz"];
    let mut names = Vec::with_capacity(PARAMS);
    for s in 0..STATIONS {
        names.push(format!("s{s}.top.dx"));
        names.push(format!("s{s}.top.dz"));
        for j in 1..RING / 2 {
            for a in axis {
                names.push(format!("s{s}.r{j}.{a}"));
            }
        }
        names.push(format!("s{s}.bottom.dx"));
        names.push(format!("s{s}.bottom.dz"));
    }
    for end in ["nose", "tail"] {
        names.push(format!("{end}.dx"));
        names.push(format!("{end}.dz"));
    }
    names
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cage_is_a_valid_closed_mesh_and_its_layout_is_complete() {
        let cage = Cage::around(1.1, 0.2, 0.2);
        crate::validity::check(&cage.mesh(&[0.0; PARAMS])).unwrap();
        assert_eq!(param_names().len(), PARAMS);
        assert_eq!(PARAMS, 95);
        // Every handle coordinate is reachable, mirrored or direct, except y on the plane.
        let mut reach = [[false; 3]; HANDLES];
        for s in &cage.slots {
            reach[s.handle][s.axis] = true;
            reach[cage.mirror[s.handle]][s.axis] = true;
        }
        for (h, r) in reach.iter().enumerate() {
            let on_plane = cage.mirror[h] == h;
            assert_eq!(*r, [true, !on_plane, true], "handle {h}");
        }
    }

    #[test]
    fn params_for_handles_inverts_handles() {
        let cage = Cage::around(1.1, 0.2, 0.2);
        let p: Vec<f64> = (0..PARAMS).map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.01).collect();
        let back = cage.params_for_handles(&cage.handles(&p));
        for (a, b) in p.iter().zip(&back) {
            assert!((a - b).abs() < 1e-6);
        }
    }
}
