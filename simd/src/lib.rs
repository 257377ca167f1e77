//! hh4b-simd: hot loops compiled again for AVX2 and for AVX-512, chosen at run time, so one
//! binary built for any x86-64 uses the vector units a CPU has (the mass fit's model and
//! normal equations, the ONNX runner's layer norms and softmax rows).
//!
//! Every version gives the same bits: the loops use only IEEE additions, multiplications,
//! divisions and square roots in a fixed order (Rust never fuses or reorders them, and FMA is
//! not enabled), whatever the width. The kernels' tests check it on every instruction set of
//! the CPU they run on.

/// A hot loop that [`run`] compiles once per instruction set.
pub trait Kernel {
    /// What the loop returns.
    type Output;
    /// The loop. Implementations are `#[inline(always)]`: the target features reach only
    /// code inlined into a compiled copy (a closure would be inlined only if the optimiser
    /// chose to, and for the normal equations it did not).
    fn run(self) -> Self::Output;
}

/// The instruction sets a kernel is compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// Whatever the binary was built for (SSE2 on a default x86-64 build).
    Baseline,
    /// AVX2: four doubles a vector.
    Avx2,
    /// AVX-512F: eight doubles a vector.
    Avx512,
}

impl Isa {
    /// Whether this CPU has the instruction set.
    pub fn is_available(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            match self {
                Isa::Baseline => true,
                Isa::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
                Isa::Avx512 => {
                    std::arch::is_x86_feature_detected!("avx2")
                        && std::arch::is_x86_feature_detected!("avx512f")
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self == Isa::Baseline
        }
    }

    /// The instruction sets this CPU has, narrowest first.
    pub fn available() -> Vec<Isa> {
        [Isa::Baseline, Isa::Avx2, Isa::Avx512]
            .into_iter()
            .filter(|isa| isa.is_available())
            .collect()
    }
}

/// For the kernels' tests: `run(isa)` on every instruction set of this CPU must equal (`==`)
/// what it gives on the baseline, which is returned (for the test's own checks). Compare bits
/// (`to_bits`) in `run`'s result where ±0 or NaN matter.
///
/// # Panics
/// When an instruction set gives another result, naming it.
pub fn same_on_every_isa<T: PartialEq + std::fmt::Debug>(mut run: impl FnMut(Isa) -> T) -> T {
    let baseline = run(Isa::Baseline);
    for isa in Isa::available() {
        assert_eq!(run(isa), baseline, "{isa:?} differs from the baseline");
    }
    baseline
}

/// Runs `kernel`, compiled for the widest instruction set the CPU has.
pub fn run<K: Kernel>(kernel: K) -> K::Output {
    let widest = [Isa::Avx512, Isa::Avx2]
        .into_iter()
        .find(|isa| isa.is_available())
        .unwrap_or(Isa::Baseline);
    run_on(widest, kernel)
}

/// Runs `kernel` compiled for `isa`, or for the baseline if the CPU lacks `isa`.
pub fn run_on<K: Kernel>(isa: Isa, kernel: K) -> K::Output {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2,avx512f")]
        fn compiled_for_avx512<K: Kernel>(kernel: K) -> K::Output {
            kernel.run()
        }
        #[target_feature(enable = "avx2")]
        fn compiled_for_avx2<K: Kernel>(kernel: K) -> K::Output {
            kernel.run()
        }
        if isa.is_available() {
            match isa {
                // SAFETY: the CPU has AVX-512F and AVX2.
                Isa::Avx512 => return unsafe { compiled_for_avx512(kernel) },
                // SAFETY: the CPU has AVX2.
                Isa::Avx2 => return unsafe { compiled_for_avx2(kernel) },
                Isa::Baseline => {}
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = isa; // only the baseline is compiled here
    kernel.run()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_result_that_depends_on_the_instruction_set_is_caught() {
        let caught = std::panic::catch_unwind(|| same_on_every_isa(|isa| isa == Isa::Baseline));
        assert_eq!(caught.is_err(), Isa::available().len() > 1);
        assert_eq!(same_on_every_isa(|_| 7), 7);
    }
}
