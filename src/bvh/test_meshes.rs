//! Test inputs for the BVH: meshes (soup, closed spheres and cubes,
//! a plane, degenerate sets), random rays, and a structural validator for built trees.

use std::collections::HashMap;

use glam::Vec3;

use super::{Aabb, Bvh, Ray, MAX_DEPTH, MAX_LEAF_SIZE};

pub use crate::harness::Rng;

/// An indexed mesh: triangles that share a vertex use the very same f32 position.
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub faces: Vec<[u32; 3]>,
}

impl Mesh {
    pub fn triangles(&self) -> Vec<[Vec3; 3]> {
        self.faces
            .iter()
            .map(|f| f.map(|i| self.positions[i as usize]))
            .collect()
    }

    /// Each undirected edge once, as vertex index pairs.
    pub fn edges(&self) -> Vec<[u32; 2]> {
        let mut seen = std::collections::BTreeSet::new();
        for f in &self.faces {
            for e in 0..3 {
                let (a, b) = (f[e], f[(e + 1) % 3]);
                seen.insert([a.min(b), a.max(b)]);
            }
        }
        seen.into_iter().collect()
    }
}

/// Random triangles of random size in `[-1, 1]^3`.
pub fn soup(n: usize, rng: &mut Rng) -> Vec<[Vec3; 3]> {
    (0..n)
        .map(|_| {
            let c = rng.vec3(-1.0, 1.0);
            let s = 0.2 * rng.f32() * rng.f32();
            [
                c + rng.vec3(-s, s),
                c + rng.vec3(-s, s),
                c + rng.vec3(-s, s),
            ]
        })
        .collect()
}

/// An icosahedron subdivided `levels` times and pushed out onto the unit sphere, centred at
/// `centre`: closed, counter-clockwise seen from outside.
pub fn icosphere(levels: u32, centre: Vec3) -> Mesh {
    let t = (1.0 + 5.0f32.sqrt()) / 2.0;
    let mut positions: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut faces: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<Vec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let p = ((positions[a as usize] + positions[b as usize]) * 0.5).normalize();
                positions.push(p);
                (positions.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(faces.len() * 4);
        for [a, b, c] in faces {
            let ab = midpoint(a, b, &mut positions);
            let bc = midpoint(b, c, &mut positions);
            let ca = midpoint(c, a, &mut positions);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = next;
    }
    for p in &mut positions {
        *p += centre;
    }
    Mesh { positions, faces }
}

/// The surface of the cube `[-1, 1]^3`, each face an `n x n` grid of quads split into two
/// triangles: closed, with many shared edges and vertices on the box planes.
pub fn grid_cube(n: u32) -> Mesh {
    let mut positions = Vec::new();
    let mut index: HashMap<[i64; 3], u32> = HashMap::new();
    let mut faces = Vec::new();
    let coord = |i: u32| -1.0 + 2.0 * i as f32 / n as f32;
    // For each face: the fixed axis, its side, and the two running axes (ordered so that
    // u x v points outward).
    for (axis, side) in [(0, 1i64), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1)] {
        let (mut ua, mut va) = ((axis + 1) % 3, (axis + 2) % 3);
        if side < 0 {
            std::mem::swap(&mut ua, &mut va);
        }
        let mut vertex = |i: u32, j: u32| {
            let mut key = [0i64; 3];
            key[axis] = if side > 0 { i64::from(n) } else { 0 };
            key[ua] = i64::from(i);
            key[va] = i64::from(j);
            *index.entry(key).or_insert_with(|| {
                positions.push(Vec3::from(key.map(|k| coord(k as u32))));
                (positions.len() - 1) as u32
            })
        };
        for i in 0..n {
            for j in 0..n {
                let (a, b, c, d) = (
                    vertex(i, j),
                    vertex(i + 1, j),
                    vertex(i + 1, j + 1),
                    vertex(i, j + 1),
                );
                faces.push([a, b, c]);
                faces.push([a, c, d]);
            }
        }
    }
    Mesh { positions, faces }
}

/// The plane z = 0 over `[0, n]^2` as unit quads split in two.
pub fn grid_plane(n: u32) -> Mesh {
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            positions.push(Vec3::new(i as f32, j as f32, 0.0));
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    let mut faces = Vec::new();
    for j in 0..n {
        for i in 0..n {
            faces.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            faces.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    Mesh { positions, faces }
}

/// `n` copies of one triangle followed by a few distinct ones.
pub fn coincident(n: usize) -> Vec<[Vec3; 3]> {
    let t = [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    ];
    let mut tris = vec![t; n];
    for i in 0..5 {
        tris.push(t.map(|p| p + Vec3::new(2.0 + i as f32, 0.0, 0.5)));
    }
    tris
}

/// Triangles in planes x = i, centred on the x axis, each 1.24 times the size of the previous
/// (400 of them stay below 1e38): every set's box is dominated by its largest member, so binned
/// SAH splits off the top sixteenth again and again, the rest shrinking by only 15/16 per level;
/// without the depth fallback that takes about log(n / 8) / log(16 / 15) = 60 levels for
/// n = 400, and more as the sets get small.
pub fn nested_growing(n: usize) -> Vec<[Vec3; 3]> {
    (0..n)
        .map(|i| {
            let x = i as f32;
            let s = 1.24f32.powi(i as i32);
            [
                Vec3::new(x, -s, -s),
                Vec3::new(x, s, -s),
                Vec3::new(x, 0.0, s),
            ]
        })
        .collect()
}

/// The bounds of a triangle set.
pub fn bounds(tris: &[[Vec3; 3]]) -> Aabb {
    tris.iter()
        .fold(Aabb::empty(), |b, t| b.union(&Aabb::from_triangle(t)))
}

/// Rays from random points in the (enlarged) bounds towards random points in the bounds: many
/// hit, many start inside the scene. A third are segments, a sixth have a zero direction
/// component.
pub fn random_rays(tris: &[[Vec3; 3]], n: usize, rng: &mut Rng) -> Vec<Ray> {
    let b = bounds(tris);
    let c = b.centroid();
    let e = b.extent().max(Vec3::splat(1e-3));
    (0..n)
        .map(|i| {
            let origin = c + e * rng.vec3(-1.0, 1.0);
            let target = c + e * rng.vec3(-0.5, 0.5);
            let mut dir = target - origin;
            if i % 6 == 5 {
                dir[i % 3] = 0.0;
            }
            let tmax = if i % 3 == 0 {
                rng.range(0.2, 1.5)
            } else {
                f32::INFINITY
            };
            Ray { origin, dir, tmax }
        })
        .collect()
}

/// Checks every structural promise of a built tree and returns its depth: `order` is a
/// permutation; leaves hold 1..=MAX_LEAF_SIZE triangles and tile the leaf order exactly once;
/// every box (as decoded from the packed nodes) contains every triangle below it; every node
/// is reached exactly once, the first interior child of a node directly follows it, and no
/// path is longer than MAX_DEPTH nodes.
pub fn validate(bvh: &Bvh, tris: &[[Vec3; 3]]) -> usize {
    let n = tris.len();
    let mut seen = vec![false; n];
    for &i in &bvh.order {
        assert!(!seen[i as usize], "triangle {i} twice in order");
        seen[i as usize] = true;
    }
    assert_eq!(bvh.order.len(), n, "order is not a permutation");

    let mut covered = vec![false; n];
    let mut reached = vec![false; bvh.nodes.len()];
    let mut depth = 0;
    // (node, depth, the boxes of the slots on the path to it)
    let mut stack = vec![(0u32, 1usize, Vec::<Aabb>::new())];
    while let Some((index, level, above)) = stack.pop() {
        assert!(!reached[index as usize], "node {index} reached twice");
        reached[index as usize] = true;
        depth = depth.max(level);
        let node = bvh.node(index).expect("node index in range");
        let mut first_interior = true;
        for c in node.children {
            let mut path = above.clone();
            path.push(c.bounds());
            if c.count > 0 {
                assert!(c.count as usize <= MAX_LEAF_SIZE, "leaf of {}", c.count);
                for k in c.index..c.index + c.count {
                    assert!(!covered[k as usize], "leaf position {k} twice");
                    covered[k as usize] = true;
                    let tb = Aabb::from_triangle(&tris[bvh.order[k as usize] as usize]);
                    for b in &path {
                        assert!(b.contains(&tb), "a box misses a triangle below it");
                    }
                }
            } else if c.index != super::EMPTY {
                if first_interior {
                    assert_eq!(c.index, index + 1, "not depth first");
                    first_interior = false;
                }
                stack.push((c.index, level + 1, path));
            } else {
                assert_eq!(c, super::Child::NONE);
            }
        }
    }
    assert!(reached.iter().all(|&r| r), "unreachable nodes");
    assert!(covered.iter().all(|&c| c), "leaf order not tiled");
    assert!(depth <= MAX_DEPTH, "depth {depth}");
    assert_eq!(bvh.stats().depth, depth);
    depth
}
