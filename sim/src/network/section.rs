//! Cross-sections of a passage and how a passage ends.

use super::NetworkError;

/// Smallest half-width or half-height of a passage, m.
pub const MIN_HALF_EXTENT_M: f64 = 0.6;
/// Largest half-width or half-height of a passage, m.
pub const MAX_HALF_EXTENT_M: f64 = 8.0;

/// The cross-section of a passage around its axis (left–right symmetric).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Section {
    /// A circle.
    Circular {
        /// Radius, m.
        radius_m: f64,
    },
    /// A circle cut by a flat floor `floor_depth_m` below the axis.
    Horseshoe {
        /// Radius of the arch, m.
        radius_m: f64,
        /// Distance from the axis down to the floor, m (0.1·r < depth ≤ r).
        floor_depth_m: f64,
    },
    /// An ellipse: wider than tall, or taller than wide.
    Elliptic {
        /// Half the width (to the left and right of the axis), m.
        half_width_m: f64,
        /// Half the height (above and below the axis), m.
        half_height_m: f64,
    },
}

/// How a passage ends at its first or last node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The passage goes on straight past the node to the edge of the meshed region, where
    /// the mesh stops: rays leave through it (a flight can end by distance there).
    Open,
    /// A flat wall across the passage at the node (a dead end; seen straight ahead at the
    /// node's distance).
    Flat,
    /// The section turned about the vertical through the node: a rounded end in plan view.
    /// Used where a passage ends inside another (a junction or a chamber).
    Round,
}

impl Section {
    /// A circular section of radius `radius_m`.
    pub fn circular(radius_m: f64) -> Section {
        Section::Circular { radius_m }
    }

    /// Signed value of the section in its plane at `lateral_m` (≥ 0, distance from the axis's
    /// vertical plane) and `up_m` (above the axis): negative inside. 1-Lipschitz, exact on the
    /// wall (the circle's and the floor's exact distance; the ellipse's scaled by its
    /// smaller half-axis).
    pub fn value(&self, lateral_m: f64, up_m: f64) -> f64 {
        match *self {
            Section::Circular { radius_m } => lateral_m.hypot(up_m) - radius_m,
            Section::Horseshoe {
                radius_m,
                floor_depth_m,
            } => (lateral_m.hypot(up_m) - radius_m).max(-floor_depth_m - up_m),
            Section::Elliptic {
                half_width_m,
                half_height_m,
            } => {
                let k = (lateral_m / half_width_m).hypot(up_m / half_height_m);
                (k - 1.0) * half_width_m.min(half_height_m)
            }
        }
    }

    /// Largest distance from the axis to the wall, m.
    pub fn reach_m(&self) -> f64 {
        match *self {
            Section::Circular { radius_m } | Section::Horseshoe { radius_m, .. } => radius_m,
            Section::Elliptic {
                half_width_m,
                half_height_m,
            } => half_width_m.max(half_height_m),
        }
    }

    /// Distance from the axis down to the floor (the section's lowest point), m.
    pub fn floor_depth_m(&self) -> f64 {
        match *self {
            Section::Circular { radius_m } => radius_m,
            Section::Horseshoe { floor_depth_m, .. } => floor_depth_m,
            Section::Elliptic { half_height_m, .. } => half_height_m,
        }
    }

    /// Smallest half-extent of the section (half the narrower of width and height), m: what
    /// the grid must resolve.
    pub fn min_half_extent_m(&self) -> f64 {
        match *self {
            Section::Circular { radius_m } => radius_m,
            Section::Horseshoe {
                radius_m,
                floor_depth_m,
            } => radius_m.min(0.5 * (radius_m + floor_depth_m)),
            Section::Elliptic {
                half_width_m,
                half_height_m,
            } => half_width_m.min(half_height_m),
        }
    }

    /// Checks the section's sizes; `what` names the passage in the error.
    pub fn validate(&self, what: &str) -> Result<(), NetworkError> {
        let extent = |name: &str, v: f64| {
            NetworkError::check(
                format!("{what}: {name}"),
                v,
                (MIN_HALF_EXTENT_M..=MAX_HALF_EXTENT_M).contains(&v),
                "0.6 ≤ x ≤ 8 m",
            )
        };
        match *self {
            Section::Circular { radius_m } => extent("radius_m", radius_m),
            Section::Horseshoe {
                radius_m,
                floor_depth_m,
            } => {
                extent("radius_m", radius_m)?;
                NetworkError::check(
                    format!("{what}: floor_depth_m"),
                    floor_depth_m,
                    floor_depth_m > 0.1 * radius_m && floor_depth_m <= radius_m,
                    "0.1·r < depth ≤ r",
                )
            }
            Section::Elliptic {
                half_width_m,
                half_height_m,
            } => {
                extent("half_width_m", half_width_m)?;
                extent("half_height_m", half_height_m)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_vanish_on_the_walls() {
        let c = Section::circular(2.0);
        assert!(c.value(2.0, 0.0).abs() < 1e-12 && c.value(0.0, -2.0).abs() < 1e-12);
        let h = Section::Horseshoe {
            radius_m: 2.0,
            floor_depth_m: 1.4,
        };
        assert!(h.value(0.0, -1.4).abs() < 1e-12);
        assert!((h.value(0.0, 0.0) + 1.4).abs() < 1e-12);
        let e = Section::Elliptic {
            half_width_m: 3.0,
            half_height_m: 1.5,
        };
        assert!(e.value(3.0, 0.0).abs() < 1e-12 && e.value(0.0, 1.5).abs() < 1e-12);
        assert!(e.value(0.0, 0.0) < 0.0 && e.value(0.0, 1.6) > 0.0);
    }

    #[test]
    fn sizes_out_of_range_are_named() {
        let err = Section::circular(0.5).validate("passage stem").unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("passage stem: radius_m") && text.contains("0.6"),
            "{text}"
        );
        let floor = Section::Horseshoe {
            radius_m: 2.0,
            floor_depth_m: 2.5,
        };
        assert!(
            floor
                .validate("p")
                .unwrap_err()
                .to_string()
                .contains("floor_depth_m")
        );
        let tall = Section::Elliptic {
            half_width_m: 1.0,
            half_height_m: 9.0,
        };
        assert!(
            tall.validate("p")
                .unwrap_err()
                .to_string()
                .contains("half_height_m")
        );
    }
}
