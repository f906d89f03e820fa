//! The geometric yaw estimator on analytic scans (tunnel_tasks::synthetic,
//! fused into the stabilized frame by tunnel_tasks::fusion): circular and
//! horseshoe sections, ψd within ±40°, roll and pitch within ±20°, lateral
//! offsets up to 1 m, with and without range noise.

use tunnel_models::geometric::circle::Circle;
use tunnel_models::geometric::{GeometricConfig, GeometricError, GeometricYaw};
use tunnel_tasks::PointCloud;
use tunnel_tasks::fusion::Fusion;
use tunnel_tasks::synthetic::SyntheticTunnel;

fn cloud_of(t: &SyntheticTunnel) -> PointCloud {
    let scan = t.scan();
    let mut cloud = PointCloud::new();
    Fusion::new(&scan)
        .step(&scan, t.roll_rad as f32, t.pitch_rad as f32, &mut cloud)
        .expect("fusion");
    cloud
}

#[test]
fn recovers_yaw_over_the_training_envelope() {
    let shapes = [
        SyntheticTunnel::circle(2.0),
        SyntheticTunnel::horseshoe(2.0, 1.2),
        SyntheticTunnel::circle(4.5).with_noise(0.01, 3),
        SyntheticTunnel::horseshoe(3.0, 1.5).with_noise(0.01, 4),
    ];
    let yaws = [-40.0, -27.0, -10.0, 0.0, 4.0, 22.0, 40.0];
    let attitudes = [(0.0, 0.0), (-20.0, 15.0), (20.0, -20.0), (12.0, 20.0)];
    let offsets = [(0.0, 0.0), (1.0, -0.3), (-0.7, 0.5)];
    let mut est = GeometricYaw::new(GeometricConfig::default());
    let (mut worst, mut count) = (0.0f64, 0);
    for shape in shapes {
        for &yaw in &yaws {
            for &(roll, pitch) in &attitudes {
                for &(oy, oz) in &offsets {
                    let t = shape.with_offset(oy, oz).with_attitude(
                        f64::to_radians(yaw),
                        f64::to_radians(roll),
                        f64::to_radians(pitch),
                    );
                    let cloud = cloud_of(&t);
                    let e = est.estimate(cloud.top(), cloud.bottom()).expect("estimate");
                    let err = (f64::from(e.psi_d_rad).to_degrees() - yaw).abs();
                    assert!(
                        err < 1.0,
                        "{shape:?} yaw {yaw} roll {roll} pitch {pitch} offset ({oy},{oz}): got {:.3}° (err {err:.3}°)",
                        f64::from(e.psi_d_rad).to_degrees()
                    );
                    let limit = if t.noise_m > 0.0 { 0.02 } else { 0.002 };
                    assert!(
                        e.residual_m < limit,
                        "{shape:?} yaw {yaw}: residual {} m",
                        e.residual_m
                    );
                    worst = worst.max(err);
                    count += 1;
                }
            }
        }
    }
    assert_eq!(count, 4 * 7 * 4 * 3);
    eprintln!("worst |error| over {count} poses: {worst:.4}°");
}

#[test]
fn circle_centre_and_radius_are_the_section() {
    // Noise-free: the fitted circle is the tunnel wall, centred at minus the offset.
    let t = SyntheticTunnel::horseshoe(2.5, 1.3)
        .with_offset(0.6, -0.4)
        .with_attitude(0.3, 0.1, -0.2);
    let cloud = cloud_of(&t);
    let e = GeometricYaw::new(GeometricConfig::default())
        .estimate(cloud.top(), cloud.bottom())
        .unwrap();
    assert!((e.radius_m - 2.5).abs() < 0.01, "radius {}", e.radius_m);
    assert!(
        (e.centre_m[0] + 0.6).abs() < 0.02 && (e.centre_m[1] - 0.4).abs() < 0.02,
        "{:?}",
        e.centre_m
    );
}

#[test]
fn wrong_yaw_has_a_larger_residual() {
    // The quality figure discriminates: the circle fitted at a yaw 15° off
    // the truth is a much worse fit than the free search's.
    let t = SyntheticTunnel::circle(2.0).with_attitude(25f64.to_radians(), 0.0, 0.0);
    let cloud = cloud_of(&t);
    let free = GeometricYaw::new(GeometricConfig::default())
        .estimate(cloud.top(), cloud.bottom())
        .unwrap();
    let pts: Vec<[f32; 3]> = cloud.top().iter().chain(cloud.bottom()).copied().collect();
    let forced = Circle::fit(&pts, &vec![1.0; pts.len()], 10f64.to_radians()).unwrap();
    assert!(
        forced.rms_m > 20.0 * f64::from(free.residual_m.max(1e-4)),
        "{forced:?} vs {free:?}"
    );
}

#[test]
fn a_best_fit_beyond_the_search_range_is_refused() {
    // The truth (25°) outside a ±10° search: the cost still falls at the
    // range's edge, and the edge is no estimate.
    let t = SyntheticTunnel::circle(2.0).with_attitude(25f64.to_radians(), 0.0, 0.0);
    let cloud = cloud_of(&t);
    let half_range_rad = 10f32.to_radians();
    let cfg = GeometricConfig {
        search_half_range_rad: half_range_rad,
        ..Default::default()
    };
    match GeometricYaw::new(cfg).estimate(cloud.top(), cloud.bottom()) {
        Err(GeometricError::BeyondSearch { psi_rad, .. }) => assert!(psi_rad > half_range_rad),
        other => panic!("{other:?}"),
    }
    // Within the range the same scan is an estimate.
    let cfg = GeometricConfig {
        search_half_range_rad: 30f32.to_radians(),
        ..Default::default()
    };
    let e = GeometricYaw::new(cfg)
        .estimate(cloud.top(), cloud.bottom())
        .unwrap();
    assert!((f64::from(e.psi_d_rad) - 25f64.to_radians()).abs() < 0.01);
}

#[test]
fn too_few_or_invalid_points_are_an_error() {
    let mut est = GeometricYaw::new(GeometricConfig::default());
    assert_eq!(
        est.estimate(&[], &[]),
        Err(GeometricError::TooFewPoints {
            found: 0,
            needed: 30
        })
    );
    let junk = [[f32::NAN, 0.0, 1.0]; 100];
    assert!(matches!(
        est.estimate(&junk, &junk),
        Err(GeometricError::TooFewPoints { found: 0, .. })
    ));
    // Non-finite points mixed into a good scan are ignored.
    let t = SyntheticTunnel::circle(2.0).with_attitude(0.2, 0.0, 0.0);
    let cloud = cloud_of(&t);
    let mut top: Vec<[f32; 3]> = cloud.top().to_vec();
    top.extend_from_slice(&junk[..10]);
    let e = est.estimate(&top, cloud.bottom()).unwrap();
    assert!((e.psi_d_rad - 0.2).abs() < 0.01);
}

/// `cloud` with a side gallery's mouth on the left: the rays that hit the
/// left wall (y > 0.3 m, |z| < `half_height_m`) within `half_width_m` ahead
/// or behind of the UAV travel on into the gallery, to its end wall at
/// y = `far_m` or its floor or ceiling at z = ∓`half_height_m`.
fn with_mouth(
    cloud: &PointCloud,
    half_width_m: f32,
    half_height_m: f32,
    far_m: f32,
) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let open = |p: &[f32; 3]| {
        if p[1] > 0.3 && p[0].abs() < half_width_m && p[2].abs() < half_height_m {
            let k = (far_m / p[1]).min(half_height_m / p[2].abs());
            [p[0] * k, p[1] * k, p[2] * k]
        } else {
            *p
        }
    };
    (
        cloud.top().iter().map(open).collect(),
        cloud.bottom().iter().map(open).collect(),
    )
}

#[test]
fn a_gallery_mouth_does_not_move_the_robust_fit() {
    let plain = GeometricConfig {
        robust_rounds: 0,
        trim_range_ratio: f32::INFINITY,
        ..Default::default()
    };
    let (mut worst_plain, mut worst_robust) = (0.0f32, 0.0f32);
    for yaw_deg in [-20.0f64, -5.0, 0.0, 10.0, 25.0] {
        let yaw = yaw_deg.to_radians();
        let t = SyntheticTunnel::horseshoe(2.5, 1.3)
            .with_offset(0.3, -0.1)
            .with_attitude(yaw, 0.05, -0.05)
            .with_noise(0.01, 5);
        let (top, bottom) = with_mouth(&cloud_of(&t), 2.0, 1.5, 8.0);
        let err = |cfg: GeometricConfig| {
            let e = GeometricYaw::new(cfg)
                .estimate(&top, &bottom)
                .expect("estimate");
            ((e.psi_d_rad as f64 - yaw).abs().to_degrees() as f32, e)
        };
        let (robust_err, robust) = err(GeometricConfig::default());
        let (plain_err, plain_e) = err(plain);
        assert!(
            robust_err < 1.0,
            "yaw {yaw_deg}°: robust {robust_err:.2}° {robust:?}"
        );
        assert!(robust.residual_m < 0.1, "{robust:?}");
        assert!(
            robust.inlier_fraction < 0.95 && robust.inlier_fraction > 0.6,
            "{robust:?}"
        );
        assert!(plain_e.residual_m > 5.0 * robust.residual_m, "{plain_e:?}");
        worst_plain = worst_plain.max(plain_err);
        worst_robust = worst_robust.max(robust_err);
    }
    eprintln!("worst |error|: plain {worst_plain:.2}°, robust {worst_robust:.2}°");
    assert!(
        worst_plain > 3.0 * worst_robust.max(0.1),
        "plain {worst_plain}°"
    );
}
