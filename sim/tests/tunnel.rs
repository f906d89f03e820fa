//! Tunnel generation: determinism, shapes, sections, roughness, node lists, errors, ψd.

use nalgebra::{Isometry3, Point3, Vector3};
use tunnel_sim::tunnel::{
    GenerateError, Node, NodeList, SectionShape, Shape, TunnelSpec, eight_crossing_height_m,
    generate,
};
use tunnel_sim::world::World;

fn coarse(shape: Shape) -> TunnelSpec {
    TunnelSpec {
        ring_step_m: 0.5,
        segments: 32,
        ..TunnelSpec::new(shape)
    }
}

#[test]
fn same_seed_same_mesh_other_seed_other_mesh() {
    let mut spec = coarse(Shape::Random);
    spec.roughness = 0.3;
    spec.seed = 11;
    let a = generate(&spec).unwrap();
    let b = generate(&spec).unwrap();
    assert_eq!(a.mesh.content_hash(), b.mesh.content_hash());
    assert_eq!(a, b);
    spec.seed = 12;
    let c = generate(&spec).unwrap();
    assert_ne!(a.mesh.content_hash(), c.mesh.content_hash());
    // The seed changes both the random axis and the wall noise.
    assert_ne!(a.axis, c.axis);
}

#[test]
fn every_shape_has_its_length_and_a_hollow_inside() {
    for name in Shape::NAMES {
        let mut spec = coarse(Shape::by_name(name).unwrap());
        spec.roughness = 0.1;
        spec.seed = 3;
        let t = generate(&spec).unwrap();
        let expect = spec.length_m;
        let plan = t.axis.length_m();
        // The eight's length is its plan-view length; its ramps add a little.
        assert!(
            (plan - expect).abs() < 0.02 * expect,
            "{name}: length {plan} vs {expect}"
        );
        assert_eq!(t.axis.is_closed(), name == "eight", "{name}");
        let world = World::from_tunnel(&t).unwrap();
        for s in t
            .axis
            .samples()
            .iter()
            .step_by(37)
            .filter(|a| a.s_m > 3.0 && a.s_m < plan - 3.0)
        {
            let c = world.clearance(&s.position);
            assert!(
                c > 0.6 * spec.radius_m && c < 1.2 * spec.radius_m,
                "{name}: clearance {c} at s = {}",
                s.s_m
            );
            // Inside on the axis whatever the heading; beside the tunnel or
            // above it, not.
            let heading = s.tangent.y.atan2(s.tangent.x);
            for h in [heading, heading + 1.0, heading - 2.0] {
                assert!(world.encloses(&s.position, h), "{name}: s = {}", s.s_m);
            }
            let left = Vector3::new(-s.tangent.y, s.tangent.x, 0.0).normalize();
            let beside = s.position + left * (2.5 * spec.radius_m);
            let above = s.position + Vector3::z() * (2.5 * spec.radius_m);
            for p in [beside, above] {
                assert!(!world.encloses(&p, heading), "{name}: s = {}", s.s_m);
            }
        }
        // Arc length is uniform and tangents are unit.
        let n = t.axis.samples().len();
        for w in t.axis.samples()[..n - 1].windows(2) {
            assert!((w[1].s_m - w[0].s_m - spec.axis_step_m).abs() < 0.01);
            assert!((w[0].tangent.norm() - 1.0).abs() < 1e-9);
        }
    }
}

#[test]
fn bends_turn_by_the_requested_angle() {
    for (shape, net_deg) in [(Shape::Curve, 90.0), (Shape::S, 0.0), (Shape::TripleS, 0.0)] {
        let t = generate(&coarse(shape)).unwrap();
        let first = t.axis.samples()[0].tangent;
        let last = t.axis.samples().last().unwrap().tangent;
        let turn = (last.y.atan2(last.x) - first.y.atan2(first.x)).to_degrees();
        assert!((turn - net_deg).abs() < 1.0, "net turn {turn}");
    }
    let s = generate(&coarse(Shape::S)).unwrap();
    let max_heading = s
        .axis
        .samples()
        .iter()
        .map(|a| a.tangent.y.atan2(a.tangent.x).to_degrees())
        .fold(f64::MIN, f64::max);
    assert!(
        (max_heading - 90.0).abs() < 1.5,
        "S bends to {max_heading}°"
    );
}

#[test]
fn random_shape_keeps_its_bounds() {
    for seed in 0..6 {
        let mut spec = coarse(Shape::Random);
        spec.seed = seed;
        let t = generate(&spec).unwrap();
        let s = t.axis.samples();
        for a in s {
            let heading = a.tangent.y.atan2(a.tangent.x).to_degrees();
            assert!(
                heading.abs() < 85.0,
                "seed {seed}: heading {heading}° at s = {}",
                a.s_m
            );
            assert!(
                a.tangent.z.abs() < 0.09,
                "seed {seed}: slope {}",
                a.tangent.z
            );
        }
        // Bounded curvature: heading changes by at most 1/(4·R) rad per metre, plus smoothing.
        for w in s.windows(10) {
            let turn = w[0].tangent.angle(&w[9].tangent);
            let ds = w[9].s_m - w[0].s_m;
            assert!(
                turn / ds < 1.2 / (4.0 * spec.radius_m),
                "seed {seed}: curvature {}",
                turn / ds
            );
        }
    }
}

#[test]
fn eight_passes_over_itself_at_the_crossing() {
    let spec = coarse(Shape::Eight);
    let t = generate(&spec).unwrap();
    let h = eight_crossing_height_m(spec.radius_m, spec.roughness);
    // Axis points above the crossing (plan origin) come in two passes h apart.
    let near: Vec<f64> = t
        .axis
        .samples()
        .iter()
        .filter(|a| a.position.x.hypot(a.position.y) < 0.2)
        .map(|a| a.position.z)
        .collect();
    let (lo, hi) = near
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, u), &z| (l.min(z), u.max(z)));
    assert!(
        (hi - lo - h).abs() < 0.05 * h,
        "passes {lo} and {hi}, expected {h} apart"
    );
    // From the upper pass, straight down hits its own floor, not the lower tube's ceiling.
    let world = World::from_tunnel(&t).unwrap();
    let down = world
        .cast_ray(&Point3::new(0.0, 0.0, hi), &-Vector3::z(), 50.0)
        .unwrap();
    assert!((down - spec.radius_m).abs() < 0.05, "down {down}");
}

#[test]
fn horseshoe_floor_is_flat_at_its_depth() {
    let mut spec = coarse(Shape::Straight);
    spec.section = SectionShape::Horseshoe { floor_depth_m: 1.2 };
    spec.segments = 64;
    let t = generate(&spec).unwrap();
    let world = World::from_tunnel(&t).unwrap();
    for y in [-0.81, 0.013, 0.79] {
        let d = world
            .cast_ray(&Point3::new(30.1, y, 0.0), &-Vector3::z(), 10.0)
            .unwrap();
        assert!((d - 1.2).abs() < 1e-6, "floor at {d} below y = {y}");
    }
    let up = world
        .cast_ray(&Point3::new(30.1, 0.013, 0.0), &Vector3::z(), 10.0)
        .unwrap();
    assert!((up - 2.0).abs() < 0.01);
}

#[test]
fn roughness_is_bounded_and_makes_narrow_spots() {
    let mut spec = coarse(Shape::Straight);
    spec.length_m = 120.0;
    spec.radius_m = 2.0;
    spec.roughness = 0.4;
    spec.seed = 5;
    let t = generate(&spec).unwrap();
    let world = World::from_tunnel(&t).unwrap();
    // Every wall vertex moved by at most roughness·R from the nominal circle.
    for v in &t.mesh.vertices[..t.mesh.vertices.len() - 2] {
        let r = v[1].hypot(v[2]);
        assert!((r - 2.0).abs() <= 0.4 * 2.0 + 1e-9, "vertex at radius {r}");
    }
    let clear: Vec<f64> = t
        .axis
        .samples()
        .iter()
        .step_by(5)
        .filter(|a| a.s_m > 3.0 && a.s_m < 117.0)
        .map(|a| world.clearance(&a.position))
        .collect();
    let min = clear.iter().copied().fold(f64::MAX, f64::min);
    let max = clear.iter().copied().fold(f64::MIN, f64::max);
    assert!(min < 0.8 * 2.0, "no narrow spot: min clearance {min}");
    assert!(max - min > 0.3, "clearance hardly varies: {min}..{max}");
    // Smooth: the wall moves little between neighbouring vertices of a ring.
    let m = spec.segments;
    let mut steepest = 0.0f64;
    for ring in t.mesh.vertices[..t.mesh.vertices.len() - 2].chunks(m) {
        for j in 0..m {
            let (a, b) = (ring[j], ring[(j + 1) % m]);
            // Distance over the nominal cylinder: arc between the angles, and along x.
            let edge = (a[0] - b[0]).hypot(std::f64::consts::TAU * 2.0 / m as f64);
            steepest = steepest.max((a[1].hypot(a[2]) - b[1].hypot(b[2])).abs() / edge);
        }
    }
    // Per-vertex jitter of the same amplitude would reach slopes of about 4.
    assert!(
        steepest < 1.5,
        "wall slope {steepest} between neighbouring vertices"
    );
}

#[test]
fn node_lists_from_toml_and_csv() {
    let dir = std::env::temp_dir().join(format!("tunnel-sim-nodes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let toml_path = dir.join("nodes.toml");
    std::fs::write(
        &toml_path,
        "[[node]]\nx = 0.0\ny = 0.0\nz = 0.0\n[[node]]\nx = 20.0\ny = 4.0\nz = 1.0\nradius = 3.0\n[[node]]\nx = 40.0\ny = 0.0\nz = 0.0\n",
    )
    .unwrap();
    let csv_path = dir.join("nodes.csv");
    std::fs::write(
        &csv_path,
        "x,y,z,radius\n0,0,0,2\n20,4,1,3\n# comment\n40,0,0,2\n",
    )
    .unwrap();
    let a = NodeList::read(&toml_path).unwrap();
    let b = NodeList::read(&csv_path).unwrap();
    assert_eq!(a.nodes.len(), 3);
    assert_eq!(
        a.nodes[1],
        Node {
            x: 20.0,
            y: 4.0,
            z: 1.0,
            radius_m: Some(3.0)
        }
    );
    assert_eq!(b.nodes[1], a.nodes[1]);
    let t = generate(&TunnelSpec {
        ring_step_m: 0.5,
        ..TunnelSpec::new(Shape::Nodes(a))
    })
    .unwrap();
    // The axis passes through the middle node, with its radius.
    let q = t.axis.nearest(&Point3::new(20.0, 4.0, 1.0));
    assert!(q.lateral_m.hypot(q.vertical_m) < 0.05);
    let r = t.axis.at(q.s_m).radius_m.unwrap();
    assert!((r - 3.0).abs() < 0.05, "radius {r}");

    std::fs::write(&csv_path, "0,0,0\n1,2\n").unwrap();
    let err = NodeList::read(&csv_path).unwrap_err().to_string();
    assert!(err.contains("nodes.csv") && err.contains("line 2"), "{err}");
    // A misspelt key is an error, not a node with its radius left out.
    std::fs::write(&toml_path, "[[node]]\nx = 0.0\ny = 0.0\nz = 0.0\nr = 3.0\n").unwrap();
    let err = NodeList::read(&toml_path).unwrap_err().to_string();
    assert!(err.contains("nodes.toml") && err.contains('r'), "{err}");
    std::fs::write(&toml_path, "[[node]]\nx = 'a'\n").unwrap();
    assert!(
        NodeList::read(&toml_path)
            .unwrap_err()
            .to_string()
            .contains("nodes.toml")
    );
    assert!(
        NodeList::read(&dir.join("missing.toml"))
            .unwrap_err()
            .to_string()
            .contains("missing.toml")
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_specs_are_errors() {
    let mut spec = coarse(Shape::Straight);
    spec.roughness = 0.9;
    assert!(matches!(
        generate(&spec),
        Err(GenerateError::InvalidParameter {
            name: "roughness",
            ..
        })
    ));
    let mut spec = coarse(Shape::Straight);
    spec.radius_m = f64::NAN;
    assert!(matches!(
        generate(&spec),
        Err(GenerateError::InvalidParameter {
            name: "radius_m",
            ..
        })
    ));
    // A 90° bend over 4 m cannot hold a 2 m tube.
    let mut spec = coarse(Shape::Curve);
    spec.length_m = 8.0;
    assert!(matches!(
        generate(&spec),
        Err(GenerateError::TooTight { .. })
    ));
    // A node list that doubles back onto itself.
    let nodes = [
        (0.0, 0.0),
        (30.0, 0.0),
        (30.0, 15.0),
        (0.0, 15.0),
        (0.0, 2.0),
    ]
    .map(|(x, y)| Node {
        x,
        y,
        z: 0.0,
        radius_m: None,
    });
    let spec = TunnelSpec::new(Shape::Nodes(NodeList {
        closed: false,
        nodes: nodes.to_vec(),
    }));
    let err = generate(&spec).unwrap_err();
    assert!(
        matches!(
            err,
            GenerateError::SelfIntersecting { .. } | GenerateError::TooTight { .. }
        ),
        "{err}"
    );
}

#[test]
fn nearest_and_psi_d_follow_the_tunnel_frame() {
    let t = generate(&coarse(Shape::Curve)).unwrap();
    let a = t.axis.at(40.0);
    let heading = a.tangent.y.atan2(a.tangent.x);
    let left = Vector3::z().cross(&a.tangent).normalize();
    let p = a.position + left * 0.7 + Vector3::z() * 0.3;
    let q = t.axis.nearest(&p);
    assert!((q.s_m - 40.0).abs() < 0.02, "s {}", q.s_m);
    assert!((q.lateral_m - 0.7).abs() < 1e-3 && (q.vertical_m - 0.3).abs() < 1e-3);
    for psi in [-0.5, 0.0, 0.3, 3.0] {
        let pose = Isometry3::new(p.coords, Vector3::z() * (heading + psi));
        assert!(
            (t.axis.psi_d(&pose) - psi).abs() < 2e-3,
            "psi {psi} -> {}",
            t.axis.psi_d(&pose)
        );
    }
    let pose = Isometry3::new(
        p.coords,
        Vector3::z() * (heading + std::f64::consts::PI + 0.1),
    );
    assert!((t.axis.psi_d(&pose) - (-std::f64::consts::PI + 0.1)).abs() < 2e-3);
    assert!(
        t.axis
            .pose_at(40.0)
            .translation
            .vector
            .relative_eq(&a.position.coords, 1e-9, 1e-9)
    );
}

#[test]
fn an_open_axis_ends_at_its_full_length() {
    for length_m in [60.0, 61.55, 50.01, 80.0] {
        for shape in [Shape::Straight, Shape::Curve] {
            let spec = TunnelSpec {
                length_m,
                ..coarse(shape.clone())
            };
            let axis = generate(&spec).unwrap().axis;
            let len = axis.length_m();
            assert!((len - length_m).abs() < 0.01, "{shape:?} {length_m}: {len}");
            let steps = axis.samples().windows(2).map(|w| w[1].s_m - w[0].s_m);
            assert!(
                steps.clone().all(|d| d > 0.5 * spec.axis_step_m - 1e-9),
                "{shape:?} {length_m}: a sliver step"
            );
        }
    }
}
