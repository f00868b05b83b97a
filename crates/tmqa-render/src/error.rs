/// What can go wrong while setting up the device or rendering.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no graphics adapter found (tried {tried}). On Debian/Ubuntu install the software \
         Vulkan driver: apt-get install libvulkan1 mesa-vulkan-drivers"
    )]
    NoAdapter { tried: String },
    #[error("cannot open the graphics device: {0}")]
    Device(String),
    #[error("rendering failed: {0}")]
    Render(String),
    #[error("invalid render request: {0}")]
    Request(String),
    #[error("ffmpeg is not installed (apt-get install ffmpeg): it encodes the MP4 videos")]
    NoFfmpeg,
    #[error("video encoding failed: {0}")]
    Video(String),
}

impl RenderError {
    /// True when no usable device exists (as opposed to a failure while using one).
    pub fn is_no_device(&self) -> bool {
        matches!(self, RenderError::NoAdapter { .. } | RenderError::Device(_))
    }
}
