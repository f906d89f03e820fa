//! The geometric yaw estimator on analytic scans (tunnel_tasks::synthetic,
//! fused into the stabilized frame by tunnel_tasks::fusion): circular and
//! horseshoe sections, ψd within ±40°, roll and pitch within ±20°, lateral
//! offsets up to 1 m, with and without range noise.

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
    // The quality figure discriminates: forcing a narrow search range away
    // from the truth gives a much worse fit than the free search.
    let t = SyntheticTunnel::circle(2.0).with_attitude(25f64.to_radians(), 0.0, 0.0);
    let cloud = cloud_of(&t);
    let free = GeometricYaw::new(GeometricConfig::default())
        .estimate(cloud.top(), cloud.bottom())
        .unwrap();
    let cfg = GeometricConfig {
        search_half_range_rad: 10f32.to_radians(),
        ..Default::default()
    };
    let forced = GeometricYaw::new(cfg)
        .estimate(cloud.top(), cloud.bottom())
        .unwrap();
    assert!(
        forced.residual_m > 20.0 * free.residual_m.max(1e-4),
        "{forced:?} vs {free:?}"
    );
    assert!((forced.psi_d_rad - 10f32.to_radians()).abs() < 0.01);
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
