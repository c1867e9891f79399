pub use lapack_faer as _;
