pub use lapack_faer as _;
pub mod poly;
pub mod rational;
