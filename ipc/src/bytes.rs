//! `SampleBytes`: a bus sample as the exact bytes it occupies in shared
//! memory, and back, with its versioned type name. A flight recorder stores
//! these bytes; a replay reads them back into the same type. Every sample is
//! `#[repr(C)]` without implicit padding (`ipc/tests/layout.rs`) and made of
//! integers and floats only, so every byte pattern of the right length is a
//! value (an untrusted one: the executive judges it as it judges the bus).
//!
//! ```
//! use tunnel_ipc::{ImuSample, SampleBytes, Zeroed};
//! let mut imu = ImuSample::zeroed();
//! imu.seq = 7;
//! let bytes = imu.as_bytes().to_vec();
//! assert_eq!(bytes.len(), 56);
//! assert_eq!(ImuSample::from_bytes(&bytes).unwrap().seq, 7);
//! assert!(ImuSample::from_bytes(&bytes[1..]).is_none());
//! assert_eq!(ImuSample::schema_name(), "tunnel::ImuSample/v1");
//! ```

use crate::Zeroed;
use core::mem::size_of;
use iceoryx2::prelude::ZeroCopySend;

/// A bus sample seen as its bytes (sealed through [`Zeroed`]: only this
/// crate's padding-free samples).
pub trait SampleBytes: Zeroed + Copy + ZeroCopySend {
    /// The sample's bytes, exactly as in shared memory.
    fn as_bytes(&self) -> &[u8] {
        // SAFETY: `Self` is a `repr(C)` sample of integers and floats with
        // no implicit padding (checked by the layout test), so every byte
        // of it is initialised.
        unsafe {
            core::slice::from_raw_parts((self as *const Self).cast::<u8>(), size_of::<Self>())
        }
    }

    /// The sample these bytes hold; `None` unless there are exactly
    /// `size_of::<Self>()` of them.
    fn from_bytes(bytes: &[u8]) -> Option<Self> {
        if bytes.len() != size_of::<Self>() {
            return None;
        }
        let mut v = Self::zeroed();
        // SAFETY: as above, and every bit pattern of `Self` is a value; the
        // lengths are equal and the regions cannot overlap.
        unsafe {
            core::ptr::copy_nonoverlapping(
                bytes.as_ptr(),
                (&mut v as *mut Self).cast::<u8>(),
                size_of::<Self>(),
            );
        }
        Some(v)
    }

    /// The versioned type name the bus checks (`tunnel::LidarSample/v1`).
    fn schema_name() -> &'static str {
        // SAFETY: reading the name iceoryx2's derive declared; nothing else.
        unsafe { <Self as ZeroCopySend>::type_name() }
    }
}

impl SampleBytes for crate::LidarSample {}
impl SampleBytes for crate::ImuSample {}
impl SampleBytes for crate::CommandSample {}
impl SampleBytes for crate::TelemetrySample {}
impl SampleBytes for crate::TruthSample {}
