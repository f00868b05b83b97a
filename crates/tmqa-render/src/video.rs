//! Turntable videos: the frames of a full turn around the vertical axis, encoded by ffmpeg
//! as the paper's study videos (H.264 in MP4, section 4.2) from raw frames on its standard
//! input, written to a temporary name and renamed when complete.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use image::RgbImage;

use crate::{Camera, GpuMesh, Mode, Normalization, RenderError, Renderer, View};

/// An ffmpeg process taking RGB frames of one size.
pub struct VideoEncoder {
    child: Child,
    partial: PathBuf,
    output: PathBuf,
    size: (u32, u32),
}

impl VideoEncoder {
    /// Starts ffmpeg for `output` (H.264, yuv420p, `bitrate_kbps`); [`RenderError::NoFfmpeg`]
    /// when it is not installed.
    pub fn start(
        output: &Path,
        width: u32,
        height: u32,
        fps: u32,
        bitrate_kbps: u32,
    ) -> Result<VideoEncoder, RenderError> {
        let partial = output.with_extension("partial.mp4");
        let child = Command::new("ffmpeg")
            .args([
                "-y",
                "-loglevel",
                "error",
                "-f",
                "rawvideo",
                "-pix_fmt",
                "rgb24",
                "-s",
            ])
            .arg(format!("{width}x{height}"))
            .args([
                "-framerate",
                &fps.to_string(),
                "-i",
                "-",
                "-c:v",
                "libx264",
                "-b:v",
            ])
            .arg(format!("{bitrate_kbps}k"))
            .args(["-pix_fmt", "yuv420p", "-f", "mp4"])
            .arg(&partial)
            .stdin(Stdio::piped())
            .spawn()
            .map_err(|e| {
                if e.kind() == std::io::ErrorKind::NotFound {
                    RenderError::NoFfmpeg
                } else {
                    RenderError::Video(format!("running ffmpeg: {e}"))
                }
            })?;
        Ok(VideoEncoder {
            child,
            partial,
            output: output.to_owned(),
            size: (width, height),
        })
    }

    pub fn push(&mut self, frame: &RgbImage) -> Result<(), RenderError> {
        if frame.dimensions() != self.size {
            return Err(RenderError::Video(format!(
                "a {}x{} frame for a {}x{} video",
                frame.width(),
                frame.height(),
                self.size.0,
                self.size.1
            )));
        }
        let stdin = self.child.stdin.as_mut().expect("stdin is piped");
        stdin.write_all(frame.as_raw()).map_err(|e| {
            RenderError::Video(format!(
                "writing a frame to ffmpeg for {}: {e}",
                self.output.display()
            ))
        })
    }

    /// Waits for ffmpeg and moves the video to its name.
    pub fn finish(mut self) -> Result<PathBuf, RenderError> {
        drop(self.child.stdin.take());
        let status = self
            .child
            .wait()
            .map_err(|e| RenderError::Video(format!("waiting for ffmpeg: {e}")))?;
        if !status.success() {
            let _ = std::fs::remove_file(&self.partial);
            return Err(RenderError::Video(format!(
                "ffmpeg failed ({status}) encoding {}",
                self.output.display()
            )));
        }
        std::fs::rename(&self.partial, &self.output)
            .map_err(|e| RenderError::Video(format!("writing {}: {e}", self.output.display())))?;
        Ok(self.output)
    }
}

/// Renders the `views` (a turn: [`View::around`]) with the camera of `normalization`,
/// handing each frame to `each` in order.
pub fn render_turntable(
    renderer: &Renderer,
    mesh: &GpuMesh,
    normalization: Normalization,
    views: &[View],
    mode: Mode,
    (width, height): (u32, u32),
    mut each: impl FnMut(usize, Camera, RgbImage) -> Result<(), RenderError>,
) -> Result<(), RenderError> {
    for (k, &view) in views.iter().enumerate() {
        let camera = Camera::new(normalization, view);
        let image = renderer.render(mesh, &camera, mode, width, height)?;
        each(k, camera, image)?;
    }
    Ok(())
}
