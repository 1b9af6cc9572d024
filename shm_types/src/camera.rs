//! RGB-D camera frames: a [`CameraFrameHeader`] (iceoryx2 user header) in front of a `[u8]`
//! payload holding `height` rows of RGB8 (`3 * width` bytes each), then `height` rows of depth as
//! little-endian u16 (`2 * width` bytes each). Pixel (u, v): u is the column (to the right), v the
//! row (down), origin at the top-left pixel's corner.

use crate::latency::LatencyTrail;
use crate::pose::Pose;
use crate::validate::{Rejection, Validate, finite, index, within};
use iceoryx2::prelude::ZeroCopySend;

/// Largest accepted image width and height, pixels (guards the payload-size arithmetic).
pub const MAX_IMAGE_SIDE: u32 = 4096;

/// Pinhole intrinsics of the colour image (depth is registered to it).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct Intrinsics {
    /// Focal length along u, pixels.
    pub fx: f64,
    /// Focal length along v, pixels.
    pub fy: f64,
    /// Principal point u, pixels.
    pub cx: f64,
    /// Principal point v, pixels.
    pub cy: f64,
}

/// A pinhole camera placed in the robot base frame: the optical frame has z forward, x right
/// (along u) and y down (along v).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinholeCamera {
    /// Intrinsics, pixels.
    pub intrinsics: Intrinsics,
    /// Pose of the optical frame in the base frame.
    pub camera_in_base: Pose,
}

impl PinholeCamera {
    /// The camera of a frame header.
    pub fn of(header: &CameraFrameHeader) -> Self {
        Self {
            intrinsics: header.intrinsics,
            camera_in_base: header.camera_in_base,
        }
    }

    /// Pixel (u, v) where a base-frame point appears, if it is in front of the camera.
    pub fn project(&self, p_in_base: [f64; 3]) -> Option<[f64; 2]> {
        let [x, y, z] = self.camera_in_base.inverse_transform_point(p_in_base);
        if z <= 1e-9 {
            return None;
        }
        let k = &self.intrinsics;
        Some([k.fx * x / z + k.cx, k.fy * y / z + k.cy])
    }

    /// Ray through pixel position (u, v): origin and direction in the base frame. The direction
    /// is scaled so that its optical-frame z component is 1: a hit at parameter t has depth t.
    pub fn ray(&self, u: f64, v: f64) -> ([f64; 3], [f64; 3]) {
        let k = &self.intrinsics;
        let d = [(u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0];
        (
            self.camera_in_base.translation_m,
            self.camera_in_base.rotate(d),
        )
    }

    /// The base-frame point seen at pixel position (u, v) with depth `depth_m` (optical z), m.
    pub fn back_project(&self, u: f64, v: f64, depth_m: f64) -> [f64; 3] {
        let (o, d) = self.ray(u, v);
        [
            o[0] + depth_m * d[0],
            o[1] + depth_m * d[1],
            o[2] + depth_m * d[2],
        ]
    }
}

/// Header of one RGB-D frame.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("igrasp.CameraFrameHeader.v1")]
#[repr(C)]
pub struct CameraFrameHeader {
    /// Frame sequence number, increasing by one per frame from 0 at camera start.
    pub seq: u64,
    /// Exposure time, CLOCK_MONOTONIC ns (also in `trail`).
    pub capture_time_ns: u64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Colour intrinsics, pixels.
    pub intrinsics: Intrinsics,
    /// Metres per depth unit (0.001 for millimetre depth). A depth of 0 means "no reading".
    pub depth_scale_m: f64,
    /// Pose of the camera optical frame (z forward, x right, y down) in the robot base frame.
    pub camera_in_base: Pose,
    /// Pipeline stamps.
    pub trail: LatencyTrail,
}

impl Default for CameraFrameHeader {
    fn default() -> Self {
        Self {
            seq: 0,
            capture_time_ns: 0,
            width: 0,
            height: 0,
            intrinsics: Intrinsics {
                fx: 1.0,
                fy: 1.0,
                cx: 0.0,
                cy: 0.0,
            },
            depth_scale_m: 0.001,
            camera_in_base: Pose::IDENTITY,
            trail: LatencyTrail::default(),
        }
    }
}

impl CameraFrameHeader {
    /// Payload bytes a frame of this size carries: 3 bytes RGB + 2 bytes depth per pixel.
    pub fn payload_len(&self) -> usize {
        frame_payload_len(self.width, self.height)
    }

    /// Checks the header against the payload it came with.
    pub fn check_with_payload(&self, payload: &[u8]) -> Result<(), Rejection> {
        self.validate()?;
        let expected = self.payload_len();
        if payload.len() != expected {
            return Err(Rejection::PayloadLength {
                expected: expected as u64,
                actual: payload.len() as u64,
            });
        }
        Ok(())
    }
}

/// Payload bytes of a `width` x `height` RGB-D frame.
pub const fn frame_payload_len(width: u32, height: u32) -> usize {
    width as usize * height as usize * 5
}

impl Validate for CameraFrameHeader {
    fn validate(&self) -> Result<(), Rejection> {
        for (field, side) in [("camera.width", self.width), ("camera.height", self.height)] {
            if side == 0 || side > MAX_IMAGE_SIDE {
                return Err(Rejection::CountOutOfRange {
                    field,
                    value: u64::from(side),
                    max: u64::from(MAX_IMAGE_SIDE),
                });
            }
        }
        let k = &self.intrinsics;
        within(
            "camera.intrinsics.fx_fy",
            &[k.fx, k.fy],
            f64::MIN_POSITIVE,
            1e6,
        )?;
        finite("camera.intrinsics.cx_cy", &[k.cx, k.cy])?;
        within(
            "camera.depth_scale_m",
            &[self.depth_scale_m],
            f64::MIN_POSITIVE,
            1.0,
        )?;
        self.camera_in_base.check("camera.camera_in_base")
    }
}

/// Read access to a validated frame.
#[derive(Debug, Clone, Copy)]
pub struct FrameView<'a> {
    /// The header.
    pub header: &'a CameraFrameHeader,
    payload: &'a [u8],
}

impl<'a> FrameView<'a> {
    /// Checks `header` against `payload`; the view exists only for consistent pairs.
    pub fn new(header: &'a CameraFrameHeader, payload: &'a [u8]) -> Result<Self, Rejection> {
        header.check_with_payload(payload)?;
        Ok(Self { header, payload })
    }

    /// RGB bytes, row-major.
    pub fn rgb(&self) -> &'a [u8] {
        &self.payload[..self.header.width as usize * self.header.height as usize * 3]
    }

    /// Depth bytes (little-endian u16), row-major.
    pub fn depth_bytes(&self) -> &'a [u8] {
        &self.payload[self.header.width as usize * self.header.height as usize * 3..]
    }

    /// RGB of pixel (u, v).
    pub fn rgb_at(&self, u: u32, v: u32) -> Result<[u8; 3], Rejection> {
        let i = self.pixel(u, v)? * 3;
        let rgb = self.rgb();
        Ok([rgb[i], rgb[i + 1], rgb[i + 2]])
    }

    /// Depth of pixel (u, v), m; 0 where the sensor had no reading.
    pub fn depth_m_at(&self, u: u32, v: u32) -> Result<f64, Rejection> {
        let i = self.pixel(u, v)? * 2;
        let d = self.depth_bytes();
        Ok(f64::from(u16::from_le_bytes([d[i], d[i + 1]])) * self.header.depth_scale_m)
    }

    fn pixel(&self, u: u32, v: u32) -> Result<usize, Rejection> {
        index("pixel.u", u64::from(u), self.header.width as usize)?;
        index("pixel.v", u64::from(v), self.header.height as usize)?;
        Ok(v as usize * self.header.width as usize + u as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(width: u32, height: u32) -> CameraFrameHeader {
        CameraFrameHeader {
            width,
            height,
            ..Default::default()
        }
    }

    #[test]
    fn projection_inverts_back_projection() {
        let cam = PinholeCamera {
            intrinsics: Intrinsics {
                fx: 600.0,
                fy: 610.0,
                cx: 320.0,
                cy: 240.0,
            },
            camera_in_base: Pose {
                translation_m: [1.1, 0.0, 0.75],
                rotation_xyzw: [
                    -0.667245983397995,
                    -0.667245983397995,
                    0.2340572529088608,
                    0.2340572529088608,
                ],
            },
        };
        let p = cam.back_project(100.5, 400.25, 0.9);
        let uv = cam.project(p).unwrap();
        assert!(
            (uv[0] - 100.5).abs() < 1e-9 && (uv[1] - 400.25).abs() < 1e-9,
            "{uv:?}"
        );
        // The principal ray looks at the table point (0.5, 0, 0).
        let centre = cam.project([0.5, 0.0, 0.0]).unwrap();
        assert!(
            (centre[0] - 320.0).abs() < 1e-6 && (centre[1] - 240.0).abs() < 1e-6,
            "{centre:?}"
        );
        assert_eq!(cam.project([2.0, 0.0, 0.75]), None, "behind the camera");
    }

    #[test]
    fn view_reads_rgb_and_depth() {
        let h = header(2, 1);
        let payload = [1, 2, 3, 4, 5, 6, 0xe8, 0x03, 0x00, 0x00];
        let view = FrameView::new(&h, &payload).unwrap();
        assert_eq!(view.rgb_at(1, 0), Ok([4, 5, 6]));
        assert!((view.depth_m_at(0, 0).unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(view.depth_m_at(1, 0), Ok(0.0));
        assert!(matches!(
            view.rgb_at(2, 0),
            Err(Rejection::IndexOutOfRange {
                field: "pixel.u",
                ..
            })
        ));
    }

    #[test]
    fn rejects_inconsistent_frames() {
        let h = header(2, 2);
        assert_eq!(
            FrameView::new(&h, &[0; 19]).unwrap_err(),
            Rejection::PayloadLength {
                expected: 20,
                actual: 19
            }
        );
        assert!(matches!(
            header(0, 2).validate(),
            Err(Rejection::CountOutOfRange {
                field: "camera.width",
                ..
            })
        ));
        assert!(header(MAX_IMAGE_SIDE + 1, 2).validate().is_err());
        let mut bad = header(2, 2);
        bad.intrinsics.fx = f64::NAN;
        assert!(matches!(bad.validate(), Err(Rejection::NonFinite { .. })));
    }
}
