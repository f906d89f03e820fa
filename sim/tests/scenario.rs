//! Scenario presets: they generate, start on the axis aligned, and match the paper's setup.

use rand::SeedableRng;
use tunnel_sim::lidar::{LidarModel, LidarPair, empty_scan_sample};
use tunnel_sim::scenario::{EndCondition, Progress, Scenario};
use tunnel_sim::tunnel::{SectionShape, Shape};
use tunnel_sim::world::World;

#[test]
fn every_preset_generates_and_starts_on_the_axis() {
    for name in Scenario::NAMES {
        let mut sc = Scenario::by_name(name).unwrap();
        assert_eq!(sc.name, name);
        if name != "rough-triple-s" {
            sc.spec.ring_step_m = 0.5;
            sc.spec.segments = 32;
        }
        let t = sc.generate().unwrap();
        let pose = sc.start_pose(&t.axis);
        let q = t.axis.nearest(&pose.translation.vector.into());
        assert!(
            q.lateral_m.abs() < 1e-6 && q.vertical_m.abs() < 1e-6,
            "{name}"
        );
        assert!(t.axis.psi_d(&pose).abs() < 1e-3, "{name}");
        let target = sc.target_progress_m(&t.axis);
        assert!(target > 20.0, "{name}: only {target} m to fly");
        if let EndCondition::DistanceAlongAxis { s_m } = sc.end {
            assert!(s_m < t.axis.length_m(), "{name}: end beyond the tunnel");
        }
    }
    assert!(
        Scenario::by_name("nope")
            .unwrap_err()
            .to_string()
            .contains("double-s, eight")
    );
}

#[test]
fn paper_parameters() {
    let d = Scenario::by_name("double-s").unwrap();
    assert_eq!(d.spec.shape, Shape::DoubleS);
    assert_eq!((d.spec.radius_m, d.spec.roughness), (2.0, 0.0));
    assert!(matches!(d.spec.section, SectionShape::Horseshoe { .. }));
    let e = Scenario::by_name("eight").unwrap();
    assert_eq!(e.spec.radius_m, 1.0);
    assert_eq!(e.end, EndCondition::Laps { laps: 10 });
    let r = Scenario::by_name("rough-triple-s").unwrap();
    assert_eq!((r.speed.vmax_mps, r.speed.vmin_mps), (3.0, 1.0));
    assert!((r.spec.length_m - 260.0).abs() < 1.0 && r.spec.roughness >= 0.2);
}

#[test]
fn rough_triple_s_is_narrow_but_flyable() {
    let sc = Scenario::by_name("rough-triple-s").unwrap();
    let t = sc.generate().unwrap();
    assert!(t.mesh.triangles.len() >= 100_000);
    let world = World::from_tunnel(&t).unwrap();
    // Away from the end caps (which sit on the axis).
    let len = t.axis.length_m();
    let clear: Vec<f64> = t
        .axis
        .samples()
        .iter()
        .step_by(5)
        .filter(|a| a.s_m > 3.0 && a.s_m < len - 3.0)
        .map(|a| world.clearance(&a.position))
        .collect();
    let min = clear.iter().copied().fold(f64::MAX, f64::min);
    println!(
        "rough-triple-s: min axis clearance {min:.3} m, radius {} m",
        sc.spec.radius_m
    );
    // Narrow spots: somewhere the wall comes within 75 % of the radius of the axis...
    assert!(min < 0.75 * sc.spec.radius_m, "min clearance {min}");
    // ...but an 80 cm-span UAV on the axis keeps at least 0.5 m to the wall everywhere.
    assert!(min > 0.4 + 0.5, "min clearance {min}");
    // The mesh is closed: every beam from the axis returns (noise-free, no dropouts).
    let mut top = LidarModel::default_top();
    top.range_noise_sigma_m = 0.0;
    let mut bottom = LidarModel::default_bottom();
    bottom.range_noise_sigma_m = 0.0;
    let lidars = LidarPair::new(top, bottom).unwrap();
    let mut scan = empty_scan_sample();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut lost = 0;
    for k in 0..100 {
        let pose = t.axis.pose_at(sc.start_s_m + k as f64 * 2.5);
        lidars.cast(&world, &pose, 0, k, &mut rng, &mut scan);
        lost += scan
            .top
            .ranges()
            .iter()
            .chain(scan.bottom.ranges())
            .filter(|r| r.is_nan())
            .count();
    }
    assert_eq!(lost, 0, "beams without return");
}

#[test]
fn progress_counts_laps_on_a_circuit() {
    let mut sc = Scenario::by_name("eight").unwrap();
    sc.spec.ring_step_m = 1.0;
    sc.spec.segments = 16;
    let t = sc.generate().unwrap();
    let len = t.axis.length_m();
    let mut p = Progress::new(0.0);
    let mut s = 0.0;
    for _ in 0..(25.0 * len) as usize {
        s = (s + 0.1) % len;
        p.update(s, &t.axis);
    }
    let laps = p.progress_m / len;
    assert!((laps - 2.5).abs() < 0.05, "laps {laps}");
}
