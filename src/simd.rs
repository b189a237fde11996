//! The instruction set the particle kernels choose at run time. Three kernels have an AVX2
//! build in intrinsics beside their portable one (`sim::pairs`' kernel sums and accelerations,
//! `sim::neighbours`' distance filter, `recon::volume`'s eq. 8 smoothing); each gives the same
//! bits as its portable twin, so a recording does not depend on the processor, and each has a
//! parity test that compares the two where the processor can run both.

/// Whether this processor runs the AVX2 builds.
pub fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// For a parity test named `test`: whether the AVX2 build can be compared with the portable one
/// on this processor. Where it cannot, the test compares nothing, and says so on stderr.
#[cfg(test)]
pub(crate) fn parity_testable(test: &str) -> bool {
    let here = has_avx2();
    if !here {
        eprintln!("{test}: skipped, this processor has no AVX2 (only the portable build runs here)");
    }
    here
}
