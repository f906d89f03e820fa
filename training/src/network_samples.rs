//! Training poses in tunnel networks: side galleries, crossings, forks, chambers with
//! dead-end pockets and dead ends, at random sizes and angles
//! ([`tunnel_sim::network::Layout`]), which the swept tubes of
//! [`crate::yaw_samples`] cannot make.
//!
//! The label is ψd against a route's axis. Where the route goes on straight (along a main
//! passage past a gallery or through a crossing, through a chamber past its pocket, towards
//! a dead end's cap) every pose is kept: the straight passage is the answer the executive
//! flies by default, and it is unambiguous. Where a route turns into a branch, the poses
//! within [`TURN_EXCLUSION_RADII`] radii (plus [`TURN_EXCLUSION_M`]) of the junction are
//! left out: there the same view belongs to either passage, and the route's fillet is no
//! passage at all.
//!
//! ```no_run
//! use rand::SeedableRng;
//! use rand_chacha::ChaCha8Rng;
//! use tunnel_training::network_samples::{network_samples, random_network};
//! let network = random_network(&mut ChaCha8Rng::seed_from_u64(3), 3, &(0.0..=0.4));
//! let samples = network_samples(&network, 50, 7)?;
//! assert_eq!(samples.len(), 50);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::ops::RangeInclusive;
use tunnel_sim::network::{
    CELLS_PER_HALF_EXTENT, JunctionKind, Layout, MAX_CHAMBER_HALF_EXTENT_M, NetworkError,
    NetworkSpec, Pocket, Route, RouteKind, RouteSpec, Section, build_mesh, chamber, dead_end, fork,
    main_line,
};
use tunnel_sim::world::World;

use crate::yaw_samples::{Imager, MIN_CLEARANCE_M, RandomPose, YawSample, YawSamplesError};

/// Arm length of the training networks, m (the presets' 50 m, shortened: the junction is
/// what they are for).
pub const NETWORK_ARM_M: f64 = 30.0;
/// A turning route's poses within this many passage radii of a junction are left out …
pub const TURN_EXCLUSION_RADII: f64 = 2.5;
/// … plus this distance, m.
pub const TURN_EXCLUSION_M: f64 = 2.0;
/// Share of the poses drawn within [`NEAR_DRAW_M`] of a junction rather than anywhere.
pub const NEAR_SHARE: f64 = 0.6;
/// How far from a junction along the route a near pose is drawn, m.
pub const NEAR_DRAW_M: f64 = 15.0;
/// Poses kept at least this far from a route's start and from its end, m.
pub const ROUTE_MARGIN_M: f64 = 2.0;

/// A network and its routes, ready to cast into.
pub struct TrainingNetwork {
    /// What it is made of.
    pub spec: NetworkSpec,
    /// Its routes.
    pub routes: Vec<RouteSpec>,
}

/// A random network: a side gallery, a crossing, a fork, a chamber with a pocket or a dead
/// end; sections circular, horseshoe or elliptic with half-extents 1–5 m; roughness drawn
/// from `roughness` (at most 0.4, the network generator's bound).
pub fn random_network(
    rng: &mut impl Rng,
    seed: u64,
    roughness: &RangeInclusive<f64>,
) -> TrainingNetwork {
    let layout = Layout {
        section: random_section(rng),
        arm_m: NETWORK_ARM_M,
    };
    let side = |rng: &mut dyn rand::RngCore| if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let (mut spec, routes) = match rng.random_range(0..20) {
        0..5 => {
            let deg = side(rng) * rng.random_range(30.0..90.0);
            let kind = if deg > 0.0 {
                RouteKind::Left
            } else {
                RouteKind::Right
            };
            main_line(&layout, &[(deg, kind)], None)
        }
        5..8 => {
            let deg: f64 = rng.random_range(60.0..90.0);
            let sides = [(deg, RouteKind::Left), (deg - 180.0, RouteKind::Right)];
            main_line(&layout, &sides, Some((deg - 180.0, deg)))
        }
        8..12 => {
            let (l, r) = (rng.random_range(20.0..90.0), rng.random_range(20.0..90.0));
            fork(&layout, &[(l, RouteKind::Left), (-r, RouteKind::Right)])
        }
        12..17 => {
            let r = layout.radius_m();
            let half = [
                rng.random_range(2.5..5.0) * r,
                rng.random_range(2.2..3.0) * r,
                rng.random_range(1.2..2.0) * layout.section.floor_depth_m().max(r),
            ]
            .map(|h: f64| h.min(MAX_CHAMBER_HALF_EXTENT_M));
            let pocket = if rng.random_bool(0.5) {
                Pocket::Side {
                    left: rng.random_bool(0.5),
                }
            } else {
                Pocket::Ahead {
                    deg: side(rng) * rng.random_range(15.0..35.0),
                }
            };
            chamber(&layout, half, pocket)
        }
        _ => dead_end(&layout, rng.random_range(30.0..60.0)),
    };
    let (lo, hi) = (roughness.start().min(0.4), roughness.end().min(0.4));
    spec.roughness = if lo < hi {
        rng.random_range(lo..hi)
    } else {
        lo
    };
    spec.seed = seed;
    spec.grid_m = (spec.min_half_extent_m() / CELLS_PER_HALF_EXTENT).min(0.25);
    TrainingNetwork { spec, routes }
}

fn random_section(rng: &mut impl Rng) -> Section {
    let r = rng.random_range(1.0..5.0);
    match rng.random_range(0..4) {
        0 | 1 => Section::circular(r),
        2 => Section::Horseshoe {
            radius_m: r,
            floor_depth_m: r * rng.random_range(0.5..0.85),
        },
        _ => Section::Elliptic {
            half_width_m: r,
            half_height_m: (r * rng.random_range(0.6..1.5)).clamp(1.0, 5.0),
        },
    }
}

/// Whether a pose at `s_m` along `route` is kept: anywhere on a straight route, away from
/// the junctions on a turning one.
fn kept(route: &Route, radius_m: f64, s_m: f64) -> bool {
    let exclusion_m = TURN_EXCLUSION_RADII * radius_m + TURN_EXCLUSION_M;
    route.kind == RouteKind::Straight
        || route
            .junctions
            .iter()
            .all(|j| j.kind != JunctionKind::Branch || (s_m - j.s_m).abs() > exclusion_m)
}

/// Where along `route` to draw a pose: near one of its junctions for a [`NEAR_SHARE`] of
/// the draws, anywhere between its start and end otherwise.
fn draw_s(rng: &mut impl Rng, route: &Route) -> f64 {
    let (lo, hi) = (
        route.start_s_m + ROUTE_MARGIN_M,
        route.end_s_m - ROUTE_MARGIN_M,
    );
    let near = !route.junctions.is_empty() && rng.random_bool(NEAR_SHARE);
    let s = if near {
        let j = &route.junctions[rng.random_range(0..route.junctions.len())];
        j.s_m + rng.random_range(-NEAR_DRAW_M..NEAR_DRAW_M)
    } else {
        rng.random_range(lo..hi)
    };
    s.clamp(lo, hi)
}

/// Places the UAV `count` times along the routes of `network` (a route drawn at random for
/// each pose) and makes the images, labelled against the route's axis. Deterministic for a
/// given `seed`.
pub fn network_samples(
    network: &TrainingNetwork,
    count: usize,
    seed: u64,
) -> Result<Vec<YawSample>, YawSamplesError> {
    let routes = network
        .routes
        .iter()
        .map(Route::new)
        .collect::<Result<Vec<_>, NetworkError>>()?;
    let world = World::new(&build_mesh(&network.spec)?, None)?;
    let radius_m = network.routes[0].radius_m;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut imager = Imager::new()?;
    let mut out = Vec::with_capacity(count);
    let mut attempts = 0usize;
    while out.len() < count && attempts < 20 * count + 100 {
        attempts += 1;
        let route = &routes[rng.random_range(0..routes.len())];
        let s = draw_s(&mut rng, route);
        if !kept(route, radius_m, s) {
            continue;
        }
        let drawn = RandomPose::draw(&mut rng, &route.axis.at(s), radius_m);
        if world.clearance(&Point3::from(drawn.pose.translation.vector)) < MIN_CLEARANCE_M {
            continue;
        }
        out.push(drawn.sample(&mut imager, &world, drawn.psi_d_rad, &mut rng)?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tunnel_sim::network::PRESET_LAYOUT;

    fn kind_of(n: &TrainingNetwork) -> &'static str {
        let named = |name: &str| n.spec.passages.iter().any(|p| p.name == name);
        if !n.spec.chambers.is_empty() {
            "chamber"
        } else if n.routes[0].ends_capped {
            "dead end"
        } else if named("cross") {
            "crossing"
        } else if named("stem") {
            "fork"
        } else {
            "gallery"
        }
    }

    #[test]
    fn random_networks_are_valid_routable_and_of_every_kind() {
        let mut kinds = std::collections::BTreeSet::new();
        for seed in 0..80u64 {
            let n = random_network(&mut ChaCha8Rng::seed_from_u64(seed), seed, &(0.0..=0.4));
            n.spec
                .validate()
                .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            for r in &n.routes {
                let route = Route::new(r).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
                assert!(
                    route.distance_m() > 20.0,
                    "seed {seed}: {}",
                    route.distance_m()
                );
            }
            assert!((0.0..=0.4).contains(&n.spec.roughness));
            kinds.insert(kind_of(&n));
        }
        assert_eq!(kinds.len(), 5, "{kinds:?}");
    }

    #[test]
    fn only_turning_routes_leave_out_the_poses_at_their_junction() {
        let (_, specs) = main_line(&PRESET_LAYOUT, &[(90.0, RouteKind::Left)], None);
        let routes: Vec<Route> = specs.iter().map(|r| Route::new(r).unwrap()).collect();
        let r = PRESET_LAYOUT.radius_m();
        let exclusion_m = TURN_EXCLUSION_RADII * r + TURN_EXCLUSION_M;
        let (straight, left) = (&routes[0], &routes[1]);
        let j = left.junctions[0].s_m;
        assert!(kept(straight, r, straight.junctions[0].s_m));
        assert!(!kept(left, r, j));
        assert!(!kept(left, r, j + exclusion_m - 0.1));
        assert!(kept(left, r, j - exclusion_m - 0.1));
        assert!(kept(left, r, j + exclusion_m + 0.1));
    }

    #[test]
    fn network_samples_repeat_for_a_seed_and_keep_the_paper_s_pose_ranges() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let network = random_network(&mut rng, 5, &(0.0..=0.0));
        let a = network_samples(&network, 30, 9).expect("samples");
        let b = network_samples(&network, 30, 9).expect("samples");
        let c = network_samples(&network, 30, 10).expect("samples");
        assert_eq!(a.len(), 30);
        let labels = |s: &[YawSample]| s.iter().map(|x| x.meta.psi_d_rad).collect::<Vec<_>>();
        assert_eq!(labels(&a), labels(&b));
        assert_eq!(a[0].image[..], b[0].image[..]);
        assert_ne!(labels(&a), labels(&c));
        let max_psi = crate::yaw_samples::MAX_PSI_RAD as f32;
        for s in &a {
            assert!(s.meta.psi_d_rad.abs() <= max_psi, "{}", s.meta.psi_d_rad);
            assert!(s.image.iter().any(|v| *v != 0.0), "an image with returns");
        }
    }
}
