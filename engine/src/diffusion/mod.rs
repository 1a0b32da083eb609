//! RAPID-Motion (paper 3.4): the pieces of the diffusion model that do not depend on a tensor
//! framework: the noise schedule, the DDIM update and the local cross-attention window. The
//! denoiser itself comes with the model issue.

pub mod schedule;
pub mod window;

pub use schedule::{NoiseSchedule, Prediction};
pub use window::cross_attention_mask;
