//! Raster images (random sparse ones and real rasters of analytic scans) and
//! seeded weights on disk, for the tests and benches of this crate and of the
//! training crate.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safetensors::Dtype;
use tunnel_tasks::raster::{IMAGE_HEIGHT, IMAGE_LEN, IMAGE_WIDTH};

use crate::arch::{Normalisation, var_shapes};
use crate::weights::{Manifest, TrainingInfo, WeightTensor};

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

/// Every variable of the network drawn from a ChaCha8 generator seeded with
/// `seed`, as the training crate's seeded init draws them (PyTorch's default
/// `U(−1/√fan_in, 1/√fan_in)`, weights and biases alike).
pub fn seeded_tensors(seed: u64) -> HashMap<String, WeightTensor> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = HashMap::new();
    // The fan-in of a bias is the fan-in of the weight just before it.
    let mut fan_in = 1usize;
    for (name, shape) in var_shapes() {
        if name.ends_with(".weight") {
            fan_in = shape[1..].iter().product();
        }
        let bound = 1.0 / (fan_in as f32).sqrt();
        let n: usize = shape.iter().product();
        let values = (0..n).map(|_| rng.random_range(-bound..bound)).collect();
        out.insert(name, WeightTensor { shape, values });
    }
    out
}

/// Writes `tensors` (f32) as a safetensors file at `path`.
pub fn write_tensors(path: &Path, tensors: &HashMap<String, WeightTensor>) {
    let bytes: Vec<(&String, &[usize], Vec<u8>)> = tensors
        .iter()
        .map(|(name, t)| {
            let le = t.values.iter().flat_map(|v| v.to_le_bytes()).collect();
            (name, t.shape.as_slice(), le)
        })
        .collect();
    let views = bytes.iter().map(|(name, shape, le)| {
        let view = safetensors::tensor::TensorView::new(Dtype::F32, shape.to_vec(), le)
            .expect("tensor view");
        (name.as_str(), view)
    });
    safetensors::serialize_to_file(views, None, path).expect("write safetensors");
}

/// Saves seeded (untrained) weights ([`seeded_tensors`]) with a manifest to
/// `dir/yaw_cnn.safetensors` and returns that path.
pub fn save_seeded_weights(dir: &Path, seed: u64, norm: Normalisation) -> PathBuf {
    let path = dir.join("yaw_cnn.safetensors");
    write_tensors(&path, &seeded_tensors(seed));
    let info = TrainingInfo {
        init_seed: seed,
        method: "seeded init, untrained (test)".into(),
        ..Default::default()
    };
    crate::weights::write_manifest(&path, &Manifest::new(norm, info)).expect("write manifest");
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

/// `v` as a boxed raster image (panics unless it has `IMAGE_LEN` values).
pub fn to_image(v: &[f32]) -> Box<tunnel_tasks::raster::Image> {
    let mut b: Box<tunnel_tasks::raster::Image> = Box::new([0.0; IMAGE_LEN]);
    b.copy_from_slice(v);
    b
}

/// Rasters of analytic two-LiDAR scans, as the executive makes them.
pub fn analytic_rasters() -> Vec<Vec<f32>> {
    let tunnels = [
        tunnel_tasks::synthetic::SyntheticTunnel::circle(1.0),
        tunnel_tasks::synthetic::SyntheticTunnel::circle(2.0).with_offset(0.8, -0.4),
        tunnel_tasks::synthetic::SyntheticTunnel::horseshoe(3.0, 1.5).with_attitude(0.5, 0.2, -0.1),
        tunnel_tasks::synthetic::SyntheticTunnel::circle(5.0).with_offset(-1.5, 1.0),
        tunnel_tasks::synthetic::SyntheticTunnel::circle(1.5)
            .with_offset(0.0, 0.6)
            .with_noise(0.02, 7),
    ];
    tunnels
        .iter()
        .map(|t| {
            let img = analytic_raster(t);
            let lit = img.iter().filter(|v| **v != 0.0).count();
            assert!(lit > 60, "{lit} lit values");
            img
        })
        .collect()
}

/// One lit pixel (all three channels) at corners, edges and the centre.
pub fn single_pixels() -> Vec<Vec<f32>> {
    let (h, w) = (IMAGE_HEIGHT - 1, IMAGE_WIDTH - 1);
    [
        (0, 0),
        (0, w),
        (h, 0),
        (h, w),
        (1, 1),
        (h - 1, w - 1),
        (0, 40),
        (h, 41),
        (30, 0),
        (29, w),
        (30, 40),
    ]
    .iter()
    .map(|&(y, x)| {
        let mut img = vec![0.0f32; IMAGE_LEN];
        for c in 0..3 {
            img[c * IMAGE_HEIGHT * IMAGE_WIDTH + y * IMAGE_WIDTH + x] = 0.3 + 0.2 * c as f32;
        }
        img
    })
    .collect()
}

/// Checks `net` on `imgs` (with `spread`, the (min, max) of its outputs on them): the
/// partial pass equals the dense one bit for bit, image after image in both orders, the
/// outputs depend on the image, and no state leaks between calls. Needs ≥ 62 images.
pub fn assert_partial_equals_dense(net: &mut crate::YawNet, imgs: &[Vec<f32>], spread: (f32, f32)) {
    // Computing only the pixels the lit ones reach is exact, bit for bit,
    // also image after image (each partial pass restores what the previous
    // one changed), in both orders and after a dense pass.
    let dense: Vec<u32> = imgs
        .iter()
        .map(|img| net.infer_dense(&to_image(img)).to_bits())
        .collect();
    let order: Vec<usize> = (0..imgs.len()).chain((0..imgs.len()).rev()).collect();
    for &i in &order {
        assert_eq!(
            net.infer(&to_image(&imgs[i])).to_bits(),
            dense[i],
            "image {i}: partial vs dense"
        );
    }
    // The outputs really depend on the image.
    assert!(spread.1 - spread.0 > 1e-4, "{spread:?}");
    // Same input twice: same answer (no state leaks between calls).
    let a = net.infer(&to_image(&imgs[3]));
    let _ = net.infer(&to_image(&imgs[61]));
    assert_eq!(a, net.infer(&to_image(&imgs[3])));
}

/// The shipped weights, in the source tree.
pub const SHIPPED_WEIGHTS: &str = crate::shipped::SOURCE_TREE;

/// The images [`SHIPPED_OUTPUT_BITS`] belong to: rasters of four analytic
/// tunnels and one random image.
pub fn shipped_test_images() -> Vec<Vec<f32>> {
    use tunnel_tasks::synthetic::SyntheticTunnel;
    vec![
        analytic_raster(&SyntheticTunnel::circle(1.0)),
        analytic_raster(&SyntheticTunnel::circle(2.0).with_offset(0.8, -0.4)),
        analytic_raster(&SyntheticTunnel::horseshoe(3.0, 1.5).with_attitude(0.5, 0.2, -0.1)),
        analytic_raster(&SyntheticTunnel::circle(5.0).with_offset(-1.5, 1.0)),
        random_sparse_image(42, 720),
    ]
}

/// The shipped CNN's outputs (f32 bits) on [`shipped_test_images`] on the
/// fused code paths (AVX2 + FMA, NEON), the same as with its weights loaded
/// through candle.
pub const SHIPPED_OUTPUT_BITS: [u32; 5] = [
    0xbc23_8f52,
    0x3c00_24af,
    0x3ef5_dfcf,
    0x3c72_2c03,
    0x3aed_e154,
];
