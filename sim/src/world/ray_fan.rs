//! A fan of rays from one origin (a LiDAR's optical centre) through the world's parry3d BVH,
//! sharing the top of the traversal between the rays.
//!
//! Every ray from an origin `o` visits the BVH nodes whose box contains `o` (their entry
//! distance is ≤ 0, so no bound ever prunes them); for a scan of 360 beams from the same
//! origin that is the same handful of nodes ~10 levels deep, walked 360 times. [`RayFan`]
//! walks them once ([`Bvh::traverse_indexed`]) and keeps the *cut* below them: the nodes
//! whose box does not contain `o` but whose parent's does. The cut covers every triangle
//! exactly once. A ray then tests the cut's boxes (a flat array), visits the entered ones
//! nearest first, and inside each runs parry3d's own traversal from that node with the same
//! box test and pruning as [`Bvh::cast_ray`] (entry distance ≥ best hit so far) and
//! parry3d's ray–triangle test. The answer is the same nearest hit as
//! [`World::cast_ray_f32`] gives, bit for bit (tests check it against that reference); only
//! the order of the visits differs. About a third fewer box tests per ray.
//!
//! A miss is retried exactly as [`World::cast_ray_f32`] does (origin nudged by
//! [`crate::world::EDGE_NUDGE_M`]), and a cut larger than [`RAY_FAN_CAPACITY`] (never seen
//! in a tunnel: ~12 nodes) makes every ray fall back to [`World::cast_ray_f32`].
//!
//! No allocation: the cut lives in a fixed array inside the [`RayFan`] (a few kB, on the
//! stack).
//!
//! ```
//! use nalgebra::{Point3, Vector3};
//! use tunnel_sim::tunnel::{generate, Shape, TunnelSpec};
//! use tunnel_sim::world::{World, to_parry};
//! let mut spec = TunnelSpec::new(Shape::Straight);
//! spec.length_m = 20.0;
//! let world = World::from_tunnel(&generate(&spec).unwrap()).unwrap();
//! let o = to_parry(&Vector3::new(10.0, 0.3, 0.1));
//! let fan = world.ray_fan(o);
//! for dir in [Vector3::z(), Vector3::y(), Vector3::new(0.6, 0.0, -0.8)] {
//!     let d = to_parry(&dir);
//!     assert_eq!(fan.cast(d, 30.0), world.cast_ray_f32(o, d, 30.0));
//! }
//! ```

use parry3d::math::{Vec3A, Vector};
use parry3d::partitioning::{Bvh, BvhNodeIndex, TraversalAction};
use parry3d::query::{Ray, RayCast};

use super::World;

/// Largest cut a [`RayFan`] holds; a larger one makes its rays use
/// [`World::cast_ray_f32`] (same results, slower).
pub const RAY_FAN_CAPACITY: usize = 64;

/// One node of the cut: its box and where to resume parry3d's traversal.
#[derive(Debug, Clone, Copy)]
struct CutNode {
    mins: Vec3A,
    maxs: Vec3A,
    node: BvhNodeIndex,
    /// The triangle if the node is a leaf, else `u32::MAX`.
    leaf: u32,
}

const EMPTY: CutNode = CutNode {
    mins: Vec3A::ZERO,
    maxs: Vec3A::ZERO,
    node: BvhNodeIndex(0),
    leaf: u32::MAX,
};

/// Rays from one origin against a [`World`]; see the module docs. Build one per origin
/// with [`World::ray_fan`], then [`RayFan::cast`] each direction.
#[derive(Debug, Clone)]
pub struct RayFan<'w> {
    world: &'w World,
    origin: Vector,
    cut: [CutNode; RAY_FAN_CAPACITY],
    len: usize,
    /// The cut fitted in `cut` (else every ray falls back to the plain cast).
    complete: bool,
}

impl<'w> RayFan<'w> {
    /// Walks the BVH nodes containing `origin` (m, world frame) and keeps the cut below
    /// them. Allocation free; the walk stops after [`RAY_FAN_CAPACITY`] cut nodes.
    pub fn new(world: &'w World, origin: Vector) -> RayFan<'w> {
        let mut fan = RayFan {
            world,
            origin,
            cut: [EMPTY; RAY_FAN_CAPACITY],
            len: 0,
            complete: true,
        };
        let o = Vec3A::from(origin);
        let (cut, len, complete) = (&mut fan.cut, &mut fan.len, &mut fan.complete);
        bvh(world).traverse_indexed(None, |n, node| {
            let (mins, maxs) = (Vec3A::from(n.mins()), Vec3A::from(n.maxs()));
            let contains = mins.cmple(o).all() && o.cmple(maxs).all();
            if contains && !n.is_leaf() {
                return TraversalAction::Continue;
            }
            let Some(slot) = cut.get_mut(*len) else {
                *complete = false;
                return TraversalAction::EarlyExit;
            };
            *slot = CutNode {
                mins,
                maxs,
                node,
                leaf: n.leaf_data().unwrap_or(u32::MAX),
            };
            *len += 1;
            TraversalAction::Prune
        });
        fan
    }

    /// The common origin of the rays, m (world frame).
    pub fn origin(&self) -> Vector {
        self.origin
    }

    /// Whether the cut fitted in [`RAY_FAN_CAPACITY`] (if not, [`RayFan::cast`] is the
    /// plain [`World::cast_ray_f32`]).
    pub fn is_complete(&self) -> bool {
        self.complete
    }

    /// Distance along the unit direction `dir` to the first wall hit within `max_m`, m;
    /// `None` if nothing is hit. The same value as
    /// `world.cast_ray_f32(self.origin(), dir, max_m)`. Allocation free.
    #[inline]
    pub fn cast(&self, dir: Vector, max_m: f32) -> Option<f32> {
        if !self.complete {
            return self.world.cast_ray_f32(self.origin, dir, max_m);
        }
        self.first_hit(dir, max_m)
            .or_else(|| self.world.cast_ray_nudged(self.origin, dir, max_m))
    }

    /// The nearest hit strictly closer than `max_m` from the exact origin (no retry).
    fn first_hit(&self, dir: Vector, max_m: f32) -> Option<f32> {
        let ray = Ray::new(self.origin, dir);
        let inv = InvRay::new(&ray);
        // Entered cut nodes, nearest entry first.
        let mut order = [(0.0f32, 0u8); RAY_FAN_CAPACITY];
        let mut n = 0;
        for (k, c) in self.cut[..self.len].iter().enumerate() {
            let t = inv.entry(c.mins, c.maxs);
            if t < max_m {
                order[n] = (t, k as u8);
                n += 1;
            }
        }
        let order = &mut order[..n];
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));

        let trimesh = &self.world.trimesh;
        let mut best = max_m;
        let mut hit = false;
        let mut leaf_test = |tri: u32, best: &mut f32| {
            if let Some(t) = trimesh.triangle(tri).cast_local_ray(&ray, *best, false)
                && t < *best
            {
                *best = t;
                hit = true;
            }
        };
        for &(entry, k) in order.iter() {
            if entry >= best {
                break;
            }
            let c = &self.cut[k as usize];
            if c.leaf != u32::MAX {
                leaf_test(c.leaf, &mut best);
                continue;
            }
            bvh(self.world).traverse_indexed(Some(c.node), |node, _| {
                if inv.entry(Vec3A::from(node.mins()), Vec3A::from(node.maxs())) >= best {
                    return TraversalAction::Prune;
                }
                if let Some(tri) = node.leaf_data() {
                    leaf_test(tri, &mut best);
                }
                TraversalAction::Continue
            });
        }
        hit.then_some(best)
    }
}

fn bvh(world: &World) -> &Bvh {
    world.trimesh.bvh()
}

/// A ray prepared for slab tests, as parry3d's own BVH ray cast prepares it (the same
/// inverse direction, so the same entry distances and the same pruning).
struct InvRay {
    origin: Vec3A,
    inv_dir: Vec3A,
}

impl InvRay {
    fn new(ray: &Ray) -> InvRay {
        let inv = |r: f32| {
            if r.abs() < f32::EPSILON {
                r.signum() / f32::EPSILON
            } else {
                1.0 / r
            }
        };
        InvRay {
            origin: Vec3A::from(ray.origin),
            inv_dir: Vec3A::new(inv(ray.dir.x), inv(ray.dir.y), inv(ray.dir.z)),
        }
    }

    /// Distance at which the ray enters the box (negative if it starts inside),
    /// `f32::MAX` if it misses it.
    #[inline(always)]
    fn entry(&self, mins: Vec3A, maxs: Vec3A) -> f32 {
        let t1 = (mins - self.origin) * self.inv_dir;
        let t2 = (maxs - self.origin) * self.inv_dir;
        let t_in = t1.min(t2).max_element();
        let t_out = t1.max(t2).min_element();
        if t_out >= t_in && t_out >= 0.0 {
            t_in
        } else {
            f32::MAX
        }
    }
}
