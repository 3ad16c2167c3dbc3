//! The networks, as candle modules: the NGDF ([`ngdf`]: pose + latent -> per-control-point
//! distances), the vector-neuron layers ([`vn`]) and the shape encoder built of them
//! ([`encoder`]), the occupancy decoder that pretrains it ([`decoder`]) and the seeded
//! initialisation of their variables ([`init`]).

pub mod decoder;
pub mod encoder;
pub mod init;
pub mod ngdf;
pub mod vn;
