//! Panics of dependencies on malformed input, turned into errors without a panic message.

use std::cell::Cell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Once;

thread_local! {
    /// Whether a panic on this thread is expected and caught ([`quietly`]).
    static PANIC_EXPECTED: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f`, turning a panic into `Err(())` without printing it.
///
/// Readers we depend on (oxyroot, parquet) panic on some malformed files; the user should see
/// our error naming the file, not a panic message. The panic hook is global, so a wrapper installed once stays silent only on
/// the thread inside `quietly` and hands every other panic to the hook it replaced.
pub fn quietly<T>(f: impl FnOnce() -> T) -> std::result::Result<T, ()> {
    static WRAP_HOOK: Once = Once::new();
    WRAP_HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !PANIC_EXPECTED.with(Cell::get) {
                previous(info);
            }
        }));
    });
    let was = PANIC_EXPECTED.with(|p| p.replace(true));
    let result = catch_unwind(AssertUnwindSafe(f));
    PANIC_EXPECTED.with(|p| p.set(was));
    result.map_err(|_| ())
}

#[cfg(test)]
mod tests {
    use super::quietly;

    #[test]
    fn a_panic_becomes_an_error_and_the_flag_is_restored() {
        assert_eq!(quietly(|| 5), Ok(5));
        assert_eq!(quietly(|| -> i32 { panic!("oxyroot gave up") }), Err(()));
        assert!(!super::PANIC_EXPECTED.with(std::cell::Cell::get));
        // Nested: the inner call must not clear the outer one's flag.
        assert_eq!(
            quietly(|| {
                let _ = quietly(|| ());
                super::PANIC_EXPECTED.with(std::cell::Cell::get)
            }),
            Ok(true)
        );
    }
}
