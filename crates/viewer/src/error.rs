//! The viewer's error type.

/// Everything that can go wrong in the viewer: the engine's errors ([`stage::StageError`]:
/// scenes, bodies, files), starting the GPU, rendering, encoding an image, running the app.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ViewerError {
    /// An error of the engine (a scene, a body, a file).
    #[error(transparent)]
    Stage(#[from] stage::StageError),
    /// The human model could not be built or queried.
    #[error("human model: {0}")]
    Model(#[from] skeleton::SkeletonError),
    /// No GPU adapter (not even a software one such as lavapipe) could be found.
    #[error(
        "no wgpu adapter found (install a Vulkan driver, e.g. `apt-get install mesa-vulkan-drivers libvulkan1`): {0}"
    )]
    NoAdapter(String),
    /// The GPU device could not be created, or failed while rendering.
    #[error("GPU error: {0}")]
    Gpu(String),
    /// An image size outside what the renderer supports.
    #[error("invalid image size {width}x{height}: each side must be 1..={max}")]
    ImageSize {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
        /// Largest side supported.
        max: u32,
    },
    /// PNG encoding or decoding failed.
    #[error("image: {0}")]
    Image(String),
    /// The interactive app could not start or stopped with an error.
    #[error("app: {0}")]
    App(String),
    /// An invalid value in the app options (environment variables).
    #[error("invalid option {name}={value}: {reason}")]
    InvalidOption {
        /// Option or environment variable name.
        name: &'static str,
        /// The value given.
        value: String,
        /// Why it was rejected.
        reason: &'static str,
    },
}
