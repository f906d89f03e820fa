//! The trained CNN shipped in `models/weights/` loads, says how it was made,
//! and reads ψd from the executive's own image of an analytic tunnel.

use tunnel_models::YawNet;
use tunnel_models::weights::load_weights;
use tunnel_tasks::PointCloud;
use tunnel_tasks::fusion::Fusion;
use tunnel_tasks::raster::{IMAGE_LEN, Image, raster};
use tunnel_tasks::synthetic::SyntheticTunnel;

const WEIGHTS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/models/weights/yaw_cnn.safetensors"
);

#[test]
fn the_shipped_weights_carry_their_provenance() {
    let w = load_weights(WEIGHTS).expect("shipped weights load");
    let t = &w.manifest.training;
    assert_eq!(t.dataset_samples, 120_000);
    assert_eq!(t.dataset_seed, Some(1));
    let rmse = t.val_rmse_deg.expect("validation RMSE recorded");
    assert!(rmse > 0.0 && rmse < 5.0, "val RMSE {rmse}");
    // The output calibration says how it was fitted, on poses other than the
    // training set's, and only enlarges small answers a little.
    let cal = w.manifest.calibration.as_ref().expect("calibrated");
    assert_ne!(cal.seed, 1, "calibrated on the training set");
    assert!(cal.samples >= 10_000, "{} poses", cal.samples);
    assert!(
        cal.command.starts_with("tunnel calibrate-yaw"),
        "{}",
        cal.command
    );
    // On the walls where the slope near zero is the network's, not the walls'.
    assert!(
        cal.command
            .contains("--roughness-min 0 --roughness-max 0.2"),
        "{}",
        cal.command
    );
    assert!(
        cal.date.len() == 10 && cal.date.starts_with("20"),
        "{}",
        cal.date
    );
    let s = cal.slope_at_zero();
    assert!((1.0..1.3).contains(&s), "slope at zero {s}");
}

#[test]
fn the_shipped_cnn_reads_yaw_in_an_analytic_tunnel() {
    let mut net = YawNet::load(WEIGHTS).unwrap();
    let mut cloud = Box::new(PointCloud::new());
    let mut image: Box<Image> = Box::new([0.0; IMAGE_LEN]);
    let mut worst = 0.0f32;
    for radius in [1.5, 2.5, 4.0] {
        for yaw_deg in [-30.0f64, -15.0, 0.0, 15.0, 30.0] {
            let scan = SyntheticTunnel::circle(radius)
                .with_offset(0.2, -0.1)
                .with_attitude(yaw_deg.to_radians(), 0.05, -0.05)
                .with_noise(0.01, 3)
                .scan();
            let mut fusion = Fusion::new(&scan);
            fusion.step(&scan, 0.05, -0.05, &mut cloud).unwrap();
            raster(cloud.points(), 0.05, -0.05, &mut image);
            let psi = net.infer(&image).to_degrees();
            worst = worst.max((psi - yaw_deg as f32).abs());
        }
    }
    assert!(worst < 8.0, "worst |ψd error| {worst}°");
}
