//! Raster images (random sparse ones and real rasters of analytic scans) and
//! seeded weights for tests, benches and examples.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tunnel_tasks::raster::{IMAGE_HEIGHT, IMAGE_LEN, IMAGE_WIDTH};

/// A CHW image with `nonzero` random pixels (of 60×80) set in all three
/// channels: channel 0 in (0, 1], channels 1 and 2 one random value each (as
/// the pitch and roll channels of a raster image would be).
pub fn random_sparse_image(seed: u64, nonzero: usize) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let plane = IMAGE_HEIGHT * IMAGE_WIDTH;
    let mut img = vec![0f32; IMAGE_LEN];
    let c1: f32 = rng.random_range(0.05..1.0);
    let c2: f32 = rng.random_range(0.05..1.0);
    for _ in 0..nonzero.min(plane) {
        let p = rng.random_range(0..plane);
        img[p] = rng.random_range(0.01..1.0);
        img[plane + p] = c1;
        img[2 * plane + p] = c2;
    }
    img
}

/// A fresh, empty temporary folder unique to this process and `tag`.
pub fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("tunnel-models-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let _ = std::fs::create_dir_all(&d);
    d
}

/// Saves seeded (untrained) weights with a default manifest to
/// `dir/yaw_cnn.safetensors` and returns that path.
pub fn save_seeded_weights(
    dir: &std::path::Path,
    seed: u64,
    norm: crate::arch::Normalisation,
) -> std::path::PathBuf {
    let vm = crate::init::init_varmap(seed).expect("init");
    let path = dir.join("yaw_cnn.safetensors");
    let info = crate::weights::TrainingInfo {
        init_seed: seed,
        method: "seeded init, untrained (test)".into(),
        ..Default::default()
    };
    crate::weights::save_weights(&vm, &path, &crate::weights::Manifest::new(norm, info))
        .expect("save");
    path
}

/// The raster image the executive would make from an analytic two-LiDAR scan
/// of `tunnel` (fusion at the tunnel's roll and pitch, then the raster), CHW.
pub fn analytic_raster(tunnel: &tunnel_tasks::synthetic::SyntheticTunnel) -> Vec<f32> {
    let scan = tunnel.scan();
    let mut cloud = tunnel_tasks::PointCloud::new();
    let (roll, pitch) = (tunnel.roll_rad as f32, tunnel.pitch_rad as f32);
    let mut img = vec![0.0f32; IMAGE_LEN];
    if tunnel_tasks::fusion::Fusion::new(&scan)
        .step(&scan, roll, pitch, &mut cloud)
        .is_ok()
        && let Ok(img_arr) = <&mut [f32; IMAGE_LEN]>::try_from(img.as_mut_slice())
    {
        tunnel_tasks::raster::raster(cloud.points(), roll, pitch, img_arr);
    }
    img
}
