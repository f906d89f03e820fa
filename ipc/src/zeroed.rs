//! `Zeroed`: build a sample in place from all-zero bytes, so a publisher can
//! loan uninitialised shared memory and fill it without a stack temporary.

use core::mem::MaybeUninit;

mod sealed {
    pub trait Sealed {}
}

/// Sample types whose all-zero bit pattern is a valid value (every field is an
/// integer, a float or an array of them). Sealed: only this crate's samples.
pub trait Zeroed: Sized + sealed::Sealed {
    /// Zeroes `slot` (for example the payload of `publisher.loan_uninit()`)
    /// and returns it initialised, ready to be filled field by field.
    fn zeroed_in_place(slot: &mut MaybeUninit<Self>) -> &mut Self {
        // SAFETY: `Self` is one of the sealed, `repr(C)` sample types below,
        // made only of integers and floats, for which all-zero bytes are valid.
        unsafe {
            slot.as_mut_ptr().write_bytes(0, 1);
            slot.assume_init_mut()
        }
    }

    /// An all-zero value.
    fn zeroed() -> Self {
        // SAFETY: as in `zeroed_in_place`.
        unsafe { MaybeUninit::zeroed().assume_init() }
    }
}

macro_rules! zeroed {
    ($($t:ty),*) => {$(
        impl sealed::Sealed for $t {}
        impl Zeroed for $t {}
    )*};
}

zeroed!(
    crate::LidarScan,
    crate::ScanSample,
    crate::LidarSample,
    crate::LidarDriverStats,
    crate::ImuSample,
    crate::FcLinkSample,
    crate::BranchSample,
    crate::CommandSample,
    crate::TelemetrySample,
    crate::TruthSample
);
