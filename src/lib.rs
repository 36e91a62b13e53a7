//! ensemble-racer: the CarRacing environment, hand-written neural nets, DDPG and the paper's
//! bootstrapped / multi-stage / ensemble methods, for native and WebAssembly targets.

/// `every_variant!(Enum: A, B, C)` gives `Enum::ALL`, every variant in the order listed, and an
/// exhaustive `match` over the same list, so that a variant added to the enum but not here is a
/// compile error ("non-exhaustive patterns") instead of a value every list silently lacks. The
/// lists built from `ALL` (the CLI's help, the facade's `catalogue()`, parsing) then follow.
macro_rules! every_variant {
    ($(#[$doc:meta])* $ty:ident: $($variant:ident),+ $(,)?) => {
        impl $ty {
            $(#[$doc])*
            pub const ALL: [$ty; [$(stringify!($variant)),+].len()] = [$($ty::$variant),+];
        }
        const _: fn($ty) = |value| match value {
            $($ty::$variant)|+ => (),
        };
    };
}
pub mod agent;
pub mod bench;
pub mod config;
pub mod env;
pub mod experiment;
pub mod files;
pub mod json;
pub mod nn;
pub mod report;
pub mod rl;
pub mod rng;
pub mod text;
pub mod train;
pub mod web;
