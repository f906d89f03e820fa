//! `YawNet` (allocation-free forward): computing only what the lit pixels
//! reach is exact, and non-finite pixels reach the output. Its agreement with
//! the candle models is tested in the training crate.

use tunnel_models::YawNet;
use tunnel_models::arch::Normalisation;
use tunnel_models::testutil::{
    analytic_raster, random_sparse_image, save_seeded_weights, temp_dir,
};
use tunnel_tasks::raster::{IMAGE_HEIGHT, IMAGE_LEN, IMAGE_WIDTH, Image};
use tunnel_tasks::synthetic::SyntheticTunnel;

fn to_image(v: &[f32]) -> Box<Image> {
    let mut b: Box<Image> = Box::new([0.0; IMAGE_LEN]);
    b.copy_from_slice(v);
    b
}

/// Rasters of analytic two-LiDAR scans, as the executive makes them.
fn analytic_rasters() -> Vec<Vec<f32>> {
    let tunnels = [
        SyntheticTunnel::circle(1.0),
        SyntheticTunnel::circle(2.0).with_offset(0.8, -0.4),
        SyntheticTunnel::horseshoe(3.0, 1.5).with_attitude(0.5, 0.2, -0.1),
        SyntheticTunnel::circle(5.0).with_offset(-1.5, 1.0),
        SyntheticTunnel::circle(1.5)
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
fn single_pixels() -> Vec<Vec<f32>> {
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

#[test]
fn partial_inference_equals_dense_bit_for_bit() {
    let dir = temp_dir("infer-partial");
    let norm = Normalisation {
        input_scale: [0.8, 1.5, 0.6],
        output_scale_rad: 0.7,
    };
    let path = save_seeded_weights(&dir, 11, norm);
    let mut net = YawNet::load(&path).unwrap();

    // Sparse like a raster image, plus an empty and a dense image, then the
    // images YawNet computes only partly: real rasters of analytic scans
    // (small to large tunnels, off-centre) and single lit pixels on the
    // corners and edges, where the zero border meets the lit region.
    let mut imgs: Vec<Vec<f32>> = (0..60u64)
        .map(|s| random_sparse_image(s, 300 + 20 * s as usize))
        .collect();
    imgs.push(vec![0.0; IMAGE_LEN]);
    imgs.push(random_sparse_image(999, 100_000));
    imgs.extend(analytic_rasters());
    imgs.extend(single_pixels());
    let mut spread = (f32::MAX, f32::MIN);
    for img in &imgs {
        let got = net.infer(&to_image(img));
        spread = (spread.0.min(got), spread.1.max(got));
    }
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

/// A non-finite pixel anywhere reaches the output (the health check then
/// rejects the estimate), on an empty image and on a real raster, and the
/// next clean image is unaffected.
#[test]
fn a_non_finite_pixel_gives_a_non_finite_output() {
    let dir = temp_dir("infer-nan");
    let path = save_seeded_weights(&dir, 5, Normalisation::default());
    let mut net = YawNet::load(&path).unwrap();
    let clean = to_image(&analytic_raster(&SyntheticTunnel::circle(2.0)));
    let want = net.infer(&clean);
    for (base, at) in [
        (vec![0.0; IMAGE_LEN], 0),
        (clean.to_vec(), 2 * 4800 + 59 * 80 + 79),
    ] {
        for bad in [f32::NAN, f32::INFINITY] {
            let mut img = base.clone();
            img[at] = bad;
            assert!(!net.infer(&to_image(&img)).is_finite(), "{bad} at {at}");
        }
    }
    assert_eq!(net.infer(&clean).to_bits(), want.to_bits());
}
