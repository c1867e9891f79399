// Links the BLAS/LAPACK symbols that clarabel's SDP cone calls (implemented on faer).
extern crate lapack_faer;
pub mod basin;
pub mod biped;
pub mod bounds;
pub mod cert;
pub mod certify;
pub mod examples;
pub mod expr;
pub mod io;
pub mod library;
pub mod ode;
pub mod poly;
pub mod primitive;
pub mod rational;
pub mod rbd;
pub mod sim;
pub mod sos;
