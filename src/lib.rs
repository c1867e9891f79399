// Links the BLAS/LAPACK symbols that clarabel's SDP cone calls (implemented on faer).
extern crate lapack_faer;
pub mod basin;
pub mod cert;
pub mod examples;
pub mod expr;
pub mod io;
pub mod poly;
pub mod rational;
pub mod sos;
