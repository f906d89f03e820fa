//! Network meshes against their analytic walls, seen through parry3d ray casts.

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::world::World;

fn world(spec: &NetworkSpec) -> World {
    World::new(&build_mesh(spec).unwrap(), None).unwrap()
}

fn capped(name: &str, a: Point3<f64>, b: Point3<f64>, section: Section) -> PassageSpec {
    PassageSpec::straight(name, &[a, b], section, [End::Flat, End::Flat])
}

/// Range from the axis of a level passage along +x to its wall, in the section plane at
/// angle `theta` from left toward up.
fn analytic_range(section: &Section, theta: f64) -> f64 {
    let (c, s) = (theta.cos(), theta.sin());
    match *section {
        Section::Circular { radius_m } => radius_m,
        Section::Horseshoe {
            radius_m,
            floor_depth_m,
        } => {
            if -s * radius_m > floor_depth_m {
                floor_depth_m / -s
            } else {
                radius_m
            }
        }
        Section::Elliptic {
            half_width_m,
            half_height_m,
        } => 1.0 / ((c / half_width_m).powi(2) + (s / half_height_m).powi(2)).sqrt(),
    }
}

#[test]
fn ranges_match_the_analytic_walls_at_the_default_grid() {
    let sections = [
        Section::circular(2.0),
        Section::Horseshoe {
            radius_m: 2.0,
            floor_depth_m: 1.4,
        },
        Section::Elliptic {
            half_width_m: 3.0,
            half_height_m: 1.5,
        },
        Section::Elliptic {
            half_width_m: 0.8,
            half_height_m: 2.0,
        },
    ];
    let y = |i: usize| 10.0 * i as f64;
    let passages = sections
        .iter()
        .enumerate()
        .map(|(i, s)| {
            capped(
                "p",
                Point3::new(0.0, y(i), 0.0),
                Point3::new(10.0, y(i), 0.0),
                *s,
            )
        })
        .collect();
    let spec = NetworkSpec::new(passages, vec![]);
    assert_eq!(spec.grid_m, DEFAULT_GRID_M);
    let world = world(&spec);
    let mut worst = 0.0_f64;
    for (i, section) in sections.iter().enumerate() {
        // Off the lattice on purpose.
        let origin = Point3::new(5.03, y(i) + 0.013, 0.021);
        for k in 0..72 {
            let theta = (k as f64 + 0.37) * std::f64::consts::TAU / 72.0;
            let dir = Vector3::new(0.0, theta.cos(), theta.sin());
            let r = world.cast_ray(&origin, &dir, 20.0).unwrap();
            // The origin's offset from the axis moves the analytic range by at most that.
            let expected = analytic_range(section, theta);
            worst = worst.max((r - expected).abs() - 0.025);
        }
        let ahead = world.cast_ray(&origin, &Vector3::x(), 20.0).unwrap();
        worst = worst.max((ahead - 4.97).abs());
    }
    eprintln!("worst range error {worst} m");
    assert!(worst < 0.05, "worst range error {worst} m");
}

/// A closed network: a T with every end capped, a rough chamber, a smooth graded passage.
fn closed_network() -> (NetworkSpec, Vec<Point3<f64>>) {
    let r = Section::circular(1.5);
    let j = Point3::new(20.0, 0.0, 0.0);
    let stem = PassageSpec::straight("stem", &[Point3::origin(), j], r, [End::Flat, End::Round]);
    let bar = capped(
        "bar",
        Point3::new(20.0, -15.0, 0.0),
        Point3::new(20.0, 15.0, 0.0),
        r,
    );
    let chamber = ChamberSpec {
        name: "c".into(),
        centre: Point3::new(20.0, 15.0, 1.0),
        yaw_rad: 0.4,
        shape: ChamberShape::Ellipsoid {
            semi_axes_m: [6.0, 4.0, 3.0],
        },
    };
    let ramp = PassageSpec {
        name: "ramp".into(),
        nodes: vec![
            Point3::new(20.0, 15.0, 0.0),
            Point3::new(30.0, 20.0, 1.5),
            Point3::new(40.0, 15.0, 3.0),
        ],
        section: Section::Horseshoe {
            radius_m: 1.5,
            floor_depth_m: 1.0,
        },
        smooth: true,
        ends: [End::Round, End::Round],
    };
    let mut spec = NetworkSpec::new(vec![stem, bar, ramp], vec![chamber]);
    spec.roughness = 0.2;
    spec.seed = 11;
    spec.grid_m = 0.2;
    let inside = vec![
        Point3::new(3.0, 0.0, 0.0),
        Point3::new(20.0, 0.0, 0.0),
        Point3::new(20.0, -13.0, 0.3),
        Point3::new(20.0, 15.0, 1.0),
        Point3::new(30.0, 19.5, 1.4),
        Point3::new(39.0, 15.2, 2.9),
    ];
    (spec, inside)
}

#[test]
fn a_closed_network_is_watertight_to_rays() {
    let (spec, inside) = closed_network();
    let field = FreeSpace::new(&spec).unwrap();
    assert!(!field.has_open_end());
    let mesh = build_mesh(&spec).unwrap();
    let mut edges = std::collections::HashMap::<(u32, u32), i32>::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_default() += if a < b { 1 } else { -1 };
        }
    }
    assert!(edges.values().all(|&n| n == 0), "open or misoriented edges");
    let world = World::new(&mesh, None).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for p in &inside {
        assert!(field.value(p) < -0.3, "{p} is not inside");
        for _ in 0..3000 {
            let d = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if d.norm() < 1e-3 {
                continue;
            }
            let dir = d.normalize();
            assert!(
                world.cast_ray(p, &dir, 500.0).is_some(),
                "ray from {p} along {dir} escapes"
            );
        }
    }
}

#[test]
fn same_spec_same_mesh() {
    let (spec, _) = closed_network();
    let a = build_mesh(&spec).unwrap();
    assert_eq!(a.content_hash(), build_mesh(&spec).unwrap().content_hash());
    let mut other = spec.clone();
    other.seed += 1;
    assert_ne!(a.content_hash(), build_mesh(&other).unwrap().content_hash());
}

fn coarse_preset(name: &str) -> Preset {
    let mut p = Preset::by_name(name).unwrap();
    p.spec.grid_m = 0.25;
    p
}

#[test]
fn a_side_gallery_mouth_is_open() {
    for (name, deg) in [("gallery-90", 90.0_f64), ("gallery-45", 45.0)] {
        let world = world(&coarse_preset(name).spec);
        let j = Point3::new(ARM_M, 0.0, 0.0);
        let a = deg.to_radians();
        let along = Vector3::new(a.cos(), a.sin(), 0.0);
        let far = world.cast_ray(&j, &along, 200.0).unwrap_or(f64::INFINITY);
        assert!(far > ARM_M, "{name}: the gallery is closed {far} m in");
        // The opposite wall of the main tunnel is where it should be.
        let right = world.cast_ray(&j, &-Vector3::y(), 200.0).unwrap();
        assert!(
            (right - PRESET_RADIUS_M).abs() < 0.1,
            "{name}: right wall at {right} m"
        );
        let exit = world.cast_ray(&Point3::new(10.0, 0.0, 0.0), &Vector3::x(), 500.0);
        assert!(
            exit.is_none_or(|d| d > 2.0 * ARM_M - 10.0),
            "{name}: the exit is closed"
        );
    }
}

#[test]
fn a_dead_end_cap_is_hit_straight_ahead() {
    let mut p = Preset::by_name("dead-end").unwrap();
    p.spec.grid_m = 0.15;
    let world = world(&p.spec);
    let origin = Point3::new(42.0, 0.0, 0.0);
    let ahead = world.cast_ray(&origin, &Vector3::x(), 100.0).unwrap();
    assert!((ahead - 18.0).abs() < 0.05, "cap at {ahead} m");
    let route = p.route(RouteKind::Straight).unwrap();
    assert_eq!(route.dead_end_s_m, Some(60.0));
}

#[test]
fn a_chamber_pocket_ends_in_a_wall() {
    let world = world(&coarse_preset("chamber").spec);
    let centre = Point3::new(ARM_M + 8.0, 0.0, 0.0);
    let pocket = world.cast_ray(&centre, &Vector3::y(), 100.0).unwrap();
    assert!(
        (pocket - (5.0 + POCKET_M)).abs() < 0.15,
        "pocket cap at {pocket} m"
    );
    let wall = world.cast_ray(&centre, &-Vector3::y(), 100.0).unwrap();
    assert!((wall - 5.0).abs() < 0.15, "chamber wall at {wall} m");
}

#[test]
fn every_route_runs_inside_the_branch_it_names() {
    for name in PRESET_NAMES {
        let preset = Preset::by_name(name).unwrap();
        let field = FreeSpace::new(&preset.spec).unwrap();
        for kind in preset.route_kinds() {
            let route = preset.route(kind).unwrap();
            let axis = &route.axis;
            let mut s = 1.5;
            while s < axis.length_m() - 1.0 {
                let p = axis.at(s).position;
                assert!(
                    field.value(&p) < -1.0,
                    "{name} {kind:?}: s = {s} m at the wall"
                );
                s += 1.0;
            }
            let last = route.junctions.last().map_or(0.0, |j| j.s_m);
            let beyond = axis.at(last + 20.0).position;
            let side = match kind {
                RouteKind::Straight => beyond.y.abs() < 0.5,
                RouteKind::Left => beyond.y > 5.0,
                RouteKind::Right => beyond.y < -5.0,
            };
            assert!(side, "{name} {kind:?}: 20 m past the junction at {beyond}");
            assert!(route.distance_m() > 2.0 * 40.0 || name == "dead-end");
            let first = route.junctions.first().map_or(60.0, |j| j.s_m);
            assert!(
                first - route.start_s_m >= 40.0,
                "{name}: junction at {first} m"
            );
        }
    }
}

#[test]
fn unknown_presets_and_routes_name_the_valid_ones() {
    let e = Preset::by_name("h").unwrap_err().to_string();
    assert!(e.contains("gallery-45") && e.contains("dead-end"), "{e}");
    let t = Preset::by_name("t").unwrap();
    assert_eq!(t.default_route(), RouteKind::Left);
    let e = t.route(RouteKind::Straight).unwrap_err().to_string();
    assert!(
        e.contains("no straight route") && e.contains("left, right"),
        "{e}"
    );
    assert_eq!(
        Preset::by_name("x").unwrap().default_route(),
        RouteKind::Straight
    );
}

#[test]
fn bad_specs_are_refused_with_reasons() {
    let a = Point3::origin();
    let b = Point3::new(10.0, 0.0, 0.0);
    let spec = |r: f64, grid_m: f64| {
        let mut s = NetworkSpec::new(vec![capped("p", a, b, Section::circular(r))], vec![]);
        s.grid_m = grid_m;
        s
    };
    let e = build_mesh(&spec(9.0, 0.1)).unwrap_err();
    assert!(matches!(e, NetworkError::InvalidParameter { .. }), "{e}");
    let e = build_mesh(&spec(0.8, 0.2)).unwrap_err();
    assert!(matches!(e, NetworkError::GridTooCoarse { .. }), "{e}");
    assert!(e.to_string().contains("too coarse"), "{e}");
    assert!(build_mesh(&spec(0.6, 0.1)).is_ok());
    let mut rough = spec(2.0, 0.2);
    rough.roughness = 0.6;
    assert!(
        build_mesh(&rough)
            .unwrap_err()
            .to_string()
            .contains("roughness")
    );
    let one = PassageSpec::straight("one", &[a], Section::circular(2.0), [End::Flat; 2]);
    let e = build_mesh(&NetworkSpec::new(vec![one], vec![])).unwrap_err();
    assert!(matches!(e, NetworkError::TooFewNodes { .. }), "{e}");
    let steep = capped(
        "steep",
        a,
        Point3::new(1.0, 0.0, 5.0),
        Section::circular(2.0),
    );
    let e = build_mesh(&NetworkSpec::new(vec![steep], vec![])).unwrap_err();
    assert!(matches!(e, NetworkError::TooSteep { .. }), "{e}");
    let e = build_mesh(&NetworkSpec::new(vec![], vec![])).unwrap_err();
    assert_eq!(e, NetworkError::Empty);
}
