//! The 3×60×80 network input image of the paper ("Proposal Details"), shared
//! by dataset generation and the executive so training and flight never differ.
//!
//! # Projection, scale and crop
//!
//! Every stabilized point (x, y, z) is projected on the body's vertical y–z
//! plane and drawn at a **fixed scale** of [`METRES_PER_PIXEL`] = 0.25 m per
//! pixel, centred on the UAV: columns cover y ∈ (−10, +10] m (left column =
//! most positive y), rows cover z ∈ (−7.5, +7.5] m (top row = highest z).
//! Points outside that window are cropped (not drawn).
//!
//! Why a fixed scale rather than normalising by the spread of the points: the
//! window holds the largest tunnel we fly (radius 5 m) with the UAV up to 2 m
//! off the axis in any direction (7 m < 7.5 m), and a fixed metric keeps the
//! image a pure function of geometry — a data-dependent scale would be
//! shifted by one missing wall or one outlier, and the network would have to
//! learn that too. The cost is resolution in small tunnels (a 2 m radius
//! tunnel spans 16 pixels).
//!
//! Only a tunnel wider than those the CNN was trained in is drawn at another
//! scale: [`raster_scaled`] with a [`shrink_factor`] of the mean distance of
//! all points from the x axis, which one outlier among hundreds barely moves,
//! draws it as a tunnel of the trained size with the same ψd, roll and pitch
//! (the executive's `[envelope] cnn_shrink_above_m`; a scan missing a wall is
//! the envelope's to refuse).
//!
//! # Channels (each in [0, 1], 0 = no point)
//!
//! Where a point falls, a pixel gets
//! - channel 0: [`encode_x`] of the point's x (signed distance along the
//!   heading; 0.05 at x ≤ −[`X_RANGE_M`], 0.5 at x = 0, 0.95 at x ≥ +X_RANGE_M),
//! - channel 1: [`encode_angle`] of the pitch, channel 2: of the roll
//!   (0.05 at ≤ −[`ANGLE_RANGE_RAD`], 0.5 level, 0.95 at ≥ +ANGLE_RANGE_RAD;
//!   a non-finite angle is drawn as level).
//!
//! When several points fall in one pixel the one with the smallest |x| (the
//! nearest to the section plane) wins — compared on the encoded value, by
//! (|v − 0.5|, v), a total order — so the image does not depend on the order
//! of the points. Non-finite points are skipped.
//! Pixels without a point are 0 in all channels.
//!
//! ```
//! use tunnel_tasks::raster::{raster, IMAGE_LEN, IMAGE_HEIGHT, IMAGE_WIDTH};
//! let mut image = [0.0f32; IMAGE_LEN];
//! let drawn = raster(&[[0.0, 0.0, 2.0]], 0.0, 0.0, &mut image);
//! assert_eq!(drawn, 1);
//! // z = 2 m → row 22 (7.5 − 2 = 5.5 m below the top, 0.25 m per row); y = 0 → column 40.
//! assert_eq!(image[22 * IMAGE_WIDTH + 40], 0.5);
//! assert_eq!(image.iter().filter(|v| **v != 0.0).count(), 3);
//! # let _ = IMAGE_HEIGHT;
//! ```

/// Image channels: 0 from the point's x distance, 1 from pitch, 2 from roll.
pub const IMAGE_CHANNELS: usize = 3;
/// Image rows (the z direction, top row = highest z).
pub const IMAGE_HEIGHT: usize = 60;
/// Image columns (the y direction, left column = most positive y).
pub const IMAGE_WIDTH: usize = 80;
/// Number of values in an image, channel-major (CHW).
pub const IMAGE_LEN: usize = IMAGE_CHANNELS * IMAGE_HEIGHT * IMAGE_WIDTH;

/// One network input, channel-major: `image[c * H * W + row * W + col]`.
pub type Image = [f32; IMAGE_LEN];

/// Scale of the projection, metres per pixel (rows and columns alike).
pub const METRES_PER_PIXEL: f32 = 0.25;
/// Half of the window's width: columns cover y ∈ (−Y_HALF_M, Y_HALF_M], m.
pub const Y_HALF_M: f32 = IMAGE_WIDTH as f32 * METRES_PER_PIXEL / 2.0;
/// Half of the window's height: rows cover z ∈ (−Z_HALF_M, Z_HALF_M], m.
pub const Z_HALF_M: f32 = IMAGE_HEIGHT as f32 * METRES_PER_PIXEL / 2.0;
/// |x| that saturates channel 0, m.
pub const X_RANGE_M: f32 = 10.0;
/// |angle| that saturates channels 1 and 2, rad (45°).
pub const ANGLE_RANGE_RAD: f32 = core::f32::consts::FRAC_PI_4;
/// Encoded values span [0.5 − ENCODE_HALF_SPAN, 0.5 + ENCODE_HALF_SPAN], so a
/// drawn pixel is never 0.
pub const ENCODE_HALF_SPAN: f32 = 0.45;

const PLANE: usize = IMAGE_HEIGHT * IMAGE_WIDTH;

/// Channel-0 value of a point at signed distance `x_m` along the heading.
pub fn encode_x(x_m: f32) -> f32 {
    0.5 + ENCODE_HALF_SPAN * (x_m / X_RANGE_M).clamp(-1.0, 1.0)
}

/// Channel-1/2 value of a pitch or roll angle, rad (non-finite → level).
pub fn encode_angle(angle_rad: f32) -> f32 {
    if angle_rad.is_finite() {
        0.5 + ENCODE_HALF_SPAN * (angle_rad / ANGLE_RANGE_RAD).clamp(-1.0, 1.0)
    } else {
        0.5
    }
}

/// Pixel (row, column) of a point at (y, z), or `None` outside the window.
pub fn pixel_of(y_m: f32, z_m: f32) -> Option<(usize, usize)> {
    let col = (Y_HALF_M - y_m) * (1.0 / METRES_PER_PIXEL);
    let row = (Z_HALF_M - z_m) * (1.0 / METRES_PER_PIXEL);
    // NaN fails both comparisons; for values ≥ 0 truncation is floor.
    if (0.0..IMAGE_WIDTH as f32).contains(&col) && (0.0..IMAGE_HEIGHT as f32).contains(&row) {
        Some((row as usize, col as usize))
    } else {
        None
    }
}

/// The tunnel radius above which the CNN's image is drawn shrunk to one of
/// this radius, m (the executive's default `[envelope] cnn_shrink_above_m`,
/// and `tunnel eval-yaw`'s; see [`shrink_factor`]). The training set, of
/// tunnels of radius 1–5 m, is drawn unshrunk.
pub const CNN_SHRINK_ABOVE_M: f32 = 4.0;

/// The radii a tunnel may be drawn shrunk to, m: the CNN was trained from 1 m,
/// and the image window's half height is 7.5 m.
pub const CNN_SHRINK_RANGE_M: core::ops::RangeInclusive<f32> = 1.0..=Z_HALF_M;

/// The mean distance of `points` (stabilized, m) from the body's forward
/// (x) axis, m: about the tunnel's radius near its axis (NaN for no point).
pub fn mean_wall_distance_m(points: &[[f32; 3]]) -> f32 {
    let sum: f32 = points.iter().map(|p| p[1].hypot(p[2])).sum();
    sum / points.len() as f32
}

/// The factor that draws a scan of a tunnel of radius `radius_m` (as the scan
/// sees it) as one of `shrink_above_m`: `shrink_above_m / radius_m` for a
/// wider tunnel, else 1 (also for a radius that is not finite or a bound that
/// is not positive).
///
/// ψd, roll and pitch are angles: a tunnel scaled about the sensor is seen by
/// the same beams at ranges scaled alike, so a wide tunnel's scan shrunk about
/// the UAV is the scan of a narrower tunnel with the same ψd, roll and pitch,
/// and the CNN, trained in tunnels of radius 1–5 m, reads it as one.
///
/// ```
/// use tunnel_tasks::raster::shrink_factor;
/// assert_eq!(shrink_factor(10.0, 4.0), 0.4);
/// assert_eq!(shrink_factor(3.0, 4.0), 1.0);
/// assert_eq!(shrink_factor(f32::NAN, 4.0), 1.0);
/// ```
pub fn shrink_factor(radius_m: f32, shrink_above_m: f32) -> f32 {
    if radius_m.is_finite() && shrink_above_m > 0.0 && radius_m > shrink_above_m {
        shrink_above_m / radius_m
    } else {
        1.0
    }
}

/// Draws stabilized points (x, y, z in m) into `out` (fully overwritten) as
/// described in the module doc; returns how many points were drawn (inside
/// the window, finite; a point hidden by a nearer one in the same pixel still
/// counts). No allocation; one pass over the points.
pub fn raster(points: &[[f32; 3]], roll_rad: f32, pitch_rad: f32, out: &mut Image) -> usize {
    raster_scaled(points, 1.0, roll_rad, pitch_rad, out)
}

/// [`raster`] of the points scaled by `scale` about the UAV (a
/// [`shrink_factor`]); `scale` 1 draws exactly what [`raster`] draws.
pub fn raster_scaled(
    points: &[[f32; 3]],
    scale: f32,
    roll_rad: f32,
    pitch_rad: f32,
    out: &mut Image,
) -> usize {
    out.fill(0.0);
    let pitch_v = encode_angle(pitch_rad);
    let roll_v = encode_angle(roll_rad);
    let mut drawn = 0;
    for &[x, y, z] in points {
        let [x, y, z] = [x * scale, y * scale, z * scale];
        if !x.is_finite() {
            continue;
        }
        let Some((row, col)) = pixel_of(y, z) else {
            continue;
        };
        drawn += 1;
        let i = row * IMAGE_WIDTH + col;
        let v = encode_x(x);
        let old = out[i];
        let better = old == 0.0 || {
            let (dn, d_old) = ((v - 0.5).abs(), (old - 0.5).abs());
            dn < d_old || (dn == d_old && v < old)
        };
        if better {
            out[i] = v;
            out[PLANE + i] = pitch_v;
            out[2 * PLANE + i] = roll_v;
        }
    }
    drawn
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orientation_crop_and_channels() {
        let mut img = [1.0f32; IMAGE_LEN];
        let pts = [
            [0.0, 9.9, 7.4],   // top-left corner
            [0.0, -9.9, -7.4], // bottom-right corner
            [0.0, 10.1, 0.0],  // cropped (too far left)
            [0.0, 0.0, -7.6],  // cropped (too low)
            [f32::NAN, 0.0, 0.0],
            [0.0, f32::NAN, 0.0],
        ];
        let n = raster(&pts, 0.2, -0.1, &mut img);
        assert_eq!(n, 2);
        assert_eq!(img[0], 0.5);
        assert_eq!(img[PLANE - 1], 0.5);
        assert!((img[PLANE] - (0.5 - 0.45 * 0.1 / ANGLE_RANGE_RAD)).abs() < 1e-6);
        assert!((img[2 * PLANE] - (0.5 + 0.45 * 0.2 / ANGLE_RANGE_RAD)).abs() < 1e-6);
        assert_eq!(img.iter().filter(|v| **v != 0.0).count(), 6);
    }

    #[test]
    fn the_mean_wall_distance_is_the_radius_on_the_axis() {
        let ring: Vec<[f32; 3]> = (0..360)
            .map(|k| {
                let a = (k as f32).to_radians();
                [a.sin(), 3.0 * a.cos(), 3.0 * a.sin()]
            })
            .collect();
        assert!((mean_wall_distance_m(&ring) - 3.0).abs() < 1e-4);
        assert!(mean_wall_distance_m(&[]).is_nan());
    }

    #[test]
    fn a_shrunk_scan_is_drawn_as_the_narrower_tunnel() {
        // A ring of radius 8 m (beyond the window's 7.5 m half-height) and x
        // = ±8 m, shrunk by 0.5, is the ring of radius 4 m at x = ±4 m.
        let ring = |r: f32| -> Vec<[f32; 3]> {
            (0..720)
                .map(|k| {
                    let a = (k as f32 * 0.5).to_radians();
                    [r * a.sin(), r * a.cos(), r * a.sin()]
                })
                .collect()
        };
        let (mut wide, mut narrow) = ([0.0; IMAGE_LEN], [0.0; IMAGE_LEN]);
        let drawn_wide = raster_scaled(&ring(8.0), shrink_factor(8.0, 4.0), 0.1, 0.0, &mut wide);
        let drawn_narrow = raster(&ring(4.0), 0.1, 0.0, &mut narrow);
        assert_eq!(drawn_wide, 720);
        assert_eq!(drawn_narrow, 720);
        assert_eq!(wide, narrow);
        assert!(
            raster(&ring(8.0), 0.1, 0.0, &mut wide) < 720,
            "unshrunk it leaves the window"
        );
    }

    #[test]
    fn nearest_to_section_plane_wins_regardless_of_order() {
        let a = [
            [3.0, 1.0, 1.0],
            [-0.4, 1.0, 1.0],
            [0.5, 1.0, 1.0],
            [0.4, 1.0, 1.0],
        ];
        let mut b = a;
        b.reverse();
        let (mut ia, mut ib) = ([0.0; IMAGE_LEN], [0.0; IMAGE_LEN]);
        raster(&a, 0.0, 0.0, &mut ia);
        raster(&b, 0.0, 0.0, &mut ib);
        assert_eq!(ia, ib);
        let (r, c) = pixel_of(1.0, 1.0).unwrap();
        let v = ia[r * IMAGE_WIDTH + c];
        assert!(v == encode_x(-0.4) || v == encode_x(0.4));
    }
}
