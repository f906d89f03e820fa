//! `YawNet` (allocation-free forward): computing only what the lit pixels
//! reach is exact, and non-finite pixels reach the output. Its agreement with
//! the candle models is tested in the training crate.

use tunnel_models::arch::Normalisation;
use tunnel_models::kernels::PATH_ENV;
use tunnel_models::testutil::{
    SHIPPED_OUTPUT_BITS, SHIPPED_WEIGHTS, analytic_raster, analytic_rasters,
    assert_partial_equals_dense, random_sparse_image, save_seeded_weights, shipped_test_images,
    single_pixels, temp_dir, to_image,
};
use tunnel_models::{CodePath, YawNet};
use tunnel_tasks::raster::IMAGE_LEN;
use tunnel_tasks::synthetic::SyntheticTunnel;

/// Every test image: sparse like a raster image, an empty and a dense image,
/// then the images YawNet computes only partly: real rasters of analytic
/// scans (small to large tunnels, off-centre) and single lit pixels on the
/// corners and edges, where the zero border meets the lit region.
fn test_images() -> Vec<Vec<f32>> {
    let mut imgs: Vec<Vec<f32>> = (0..60u64)
        .map(|s| random_sparse_image(s, 300 + 20 * s as usize))
        .collect();
    imgs.push(vec![0.0; IMAGE_LEN]);
    imgs.push(random_sparse_image(999, 100_000));
    imgs.extend(analytic_rasters());
    imgs.extend(single_pixels());
    imgs
}

/// Seeded weights with a non-trivial normalisation.
fn seeded_net(tag: &str) -> YawNet {
    let dir = temp_dir(tag);
    let norm = Normalisation {
        input_scale: [0.8, 1.5, 0.6],
        output_scale_rad: 0.7,
    };
    YawNet::load(save_seeded_weights(&dir, 11, norm)).unwrap()
}

/// The fused path of this architecture (AVX2 + FMA or NEON): the tests below
/// need it, so a CPU without it fails them rather than skipping them.
fn fused_path() -> CodePath {
    let path = if cfg!(target_arch = "aarch64") {
        CodePath::Neon
    } else {
        CodePath::Avx2Fma
    };
    assert!(path.available(), "{path:?} is not available on this CPU");
    path
}

#[test]
fn partial_inference_equals_dense_bit_for_bit_on_every_path() {
    let mut net = seeded_net("infer-partial");
    let imgs = test_images();
    for path in [CodePath::Portable, fused_path()] {
        net.set_code_path(path).unwrap();
        assert_eq!(net.code_path(), path);
        let mut spread = (f32::MAX, f32::MIN);
        for img in &imgs {
            let got = net.infer(&to_image(img));
            spread = (spread.0.min(got), spread.1.max(got));
        }
        assert_partial_equals_dense(&mut net, &imgs, spread);
    }
}

/// The fused path (AVX2 + FMA on x86_64, NEON on aarch64) within 1e-5 rad of
/// the portable dense pass on every test image.
#[test]
fn the_fused_path_is_within_1e_5_of_the_portable_dense_pass() {
    let mut net = seeded_net("infer-paths");
    let imgs = test_images();
    net.set_code_path(CodePath::Portable).unwrap();
    let want: Vec<f32> = imgs.iter().map(|i| net.infer_dense(&to_image(i))).collect();
    net.set_code_path(fused_path()).unwrap();
    let mut worst = 0f32;
    for (img, want) in imgs.iter().zip(&want) {
        let got = net.infer(&to_image(img));
        worst = worst.max((got - want).abs());
    }
    assert!(worst <= 1e-5, "worst |fused − portable| {worst} rad");
    // The paths do differ (fused against separate rounding), so this
    // compares two computations, not one.
    let differ = imgs
        .iter()
        .zip(&want)
        .filter(|(i, w)| net.infer_dense(&to_image(i)).to_bits() != w.to_bits())
        .count();
    assert!(differ > 0, "the fused and portable paths agree bit for bit");
}

/// The shipped CNN on the fused path gives [`SHIPPED_OUTPUT_BITS`] (its raw
/// output), the outputs of the AVX2 + FMA path on x86_64: NEON on aarch64
/// gives the same bits; `infer` reports them through the manifest's
/// calibration.
#[test]
fn the_fused_path_gives_the_shipped_cnn_s_bits() {
    let mut net = YawNet::load(SHIPPED_WEIGHTS).unwrap();
    net.set_code_path(fused_path()).unwrap();
    let map = *net.output_map();
    assert!(!map.is_identity(), "the shipped manifest is calibrated");
    for (i, (img, want)) in shipped_test_images()
        .iter()
        .zip(SHIPPED_OUTPUT_BITS)
        .enumerate()
    {
        let got = net.infer_raw(&to_image(img));
        assert_eq!(got.to_bits(), want, "image {i}: {got}");
        let calibrated = net.infer(&to_image(img));
        assert_eq!(calibrated.to_bits(), map.apply(got).to_bits(), "image {i}");
        // The map keeps the sign and, near zero, enlarges the answer.
        assert!(calibrated * got >= 0.0, "image {i}");
        if got.abs() < 0.11 {
            assert!(
                calibrated.abs() >= got.abs(),
                "image {i}: {got} → {calibrated}"
            );
        }
    }
}

/// [`CodePath::detect`] takes the fused path unless `TUNNEL_CNN_PATH=portable`.
#[test]
fn the_environment_forces_the_portable_path() {
    assert_eq!(CodePath::detect(), fused_path());
    // SAFETY: the other tests of this binary read the environment only
    // through std (which locks it) and set their code path themselves or do
    // not depend on it.
    unsafe { std::env::set_var(PATH_ENV, "portable") };
    let net = YawNet::load(SHIPPED_WEIGHTS).unwrap();
    unsafe { std::env::remove_var(PATH_ENV) };
    assert_eq!(net.code_path(), CodePath::Portable);
    assert_eq!(
        YawNet::load(SHIPPED_WEIGHTS).unwrap().code_path(),
        fused_path()
    );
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
