//! Wire types shared by the IBRI tracking service and its clients.
//!
//! Everything that crosses a process boundary is defined here, once, so that
//! the daemon, the cameras and the perception modules agree on it by
//! construction.

pub mod pixel;

pub use pixel::PixelFormat;
