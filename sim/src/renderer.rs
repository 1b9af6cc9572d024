//! Renders a [`Scene`] into an RGB-D frame like a RealSense D415's: one parry3d ray cast per pixel
//! centre through a BVH over the scene's solids, Lambertian shading, and (optionally) the
//! sensor's depth noise, which grows with z^2, and its missing depth at silhouettes.

use crate::scene::Scene;
use crate::solid::{Solid, scene_solids, scene_solids_at};
use igrasp_config::CameraConfig;
use parry3d::math::Vector;
use parry3d::partitioning::{Bvh, BvhBuildStrategy};
use parry3d::query::Ray;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shm_types::{CameraFrameHeader, Intrinsics, PinholeCamera, Pose};

/// Height of the floor around the table, base frame, m.
const FLOOR_Z_M: f32 = -0.75;
const FLOOR_RGB: [u8; 3] = [90, 90, 95];
/// Direction towards the light, base frame (above, towards the camera).
const LIGHT: Vector = Vector::new(0.4, 0.2, 1.0);
/// Share of the light that reaches every surface whatever its normal.
const AMBIENT: f32 = 0.35;
/// Farthest surface the camera sees, m.
const MAX_RANGE_M: f32 = 5.0;

/// The sensor's imperfections; [`SensorNoise::NONE`] renders the ideal frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorNoise {
    /// Standard deviation of depth at 1 m; it grows with z^2 (stereo), m.
    pub depth_sigma_at_1m_m: f32,
    /// Depth step between neighbouring pixels that makes a silhouette, m.
    pub silhouette_step_m: f32,
    /// Probability that the far pixel of a silhouette has no depth.
    pub silhouette_dropout: f32,
    /// Standard deviation of each colour channel, 8-bit units.
    pub color_sigma: f32,
    /// Seed of this frame's noise.
    pub seed: u64,
}

impl SensorNoise {
    /// No noise at all.
    pub const NONE: Self = Self {
        depth_sigma_at_1m_m: 0.0,
        silhouette_step_m: f32::INFINITY,
        silhouette_dropout: 0.0,
        color_sigma: 0.0,
        seed: 0,
    };

    /// A D415 at its default preset (RMS error about 0.2 % of z^2 / 1 m), frame `seed`.
    pub fn d415(seed: u64) -> Self {
        Self {
            depth_sigma_at_1m_m: 0.0024,
            silhouette_step_m: 0.02,
            silhouette_dropout: 0.6,
            color_sigma: 2.0,
            seed,
        }
    }
}

/// The header a camera with `config` puts on its frames (seq and stamps zero).
pub fn frame_header(config: &CameraConfig) -> CameraFrameHeader {
    CameraFrameHeader {
        width: config.width_px,
        height: config.height_px,
        intrinsics: Intrinsics {
            fx: config.fx_px,
            fy: config.fy_px,
            cx: config.cx_px,
            cy: config.cy_px,
        },
        depth_scale_m: config.depth_scale_m,
        camera_in_base: Pose {
            translation_m: config.camera_in_base.translation_m,
            rotation_xyzw: config.camera_in_base.rotation_xyzw,
        },
        ..Default::default()
    }
}

/// A scene prepared for rendering: its solids and a BVH over their boxes.
pub struct Renderer {
    solids: Vec<Solid>,
    bvh: Bvh,
}

impl Renderer {
    /// Prepares `scene`.
    pub fn new(scene: &Scene) -> Self {
        Self::of_solids(scene_solids(scene))
    }

    /// Prepares `scene` with its objects where `poses` puts them (those it names).
    pub fn with_poses(scene: &Scene, poses: &[shm_types::PlacedObject]) -> Self {
        Self::of_solids(scene_solids_at(scene, |id| {
            let p = poses.iter().find(|p| p.id == id)?;
            let [x, y, z] = p.position_in_base_m.map(|v| v as f32);
            let [qx, qy, qz, qw] = p.orientation_xyzw.map(|v| v as f32);
            Some(parry3d::math::Pose::from_parts(
                parry3d::math::Vector::new(x, y, z),
                parry3d::math::Rotation::from_xyzw(qx, qy, qz, qw).normalize(),
            ))
        }))
    }

    fn of_solids(solids: Vec<Solid>) -> Self {
        let boxes: Vec<_> = solids
            .iter()
            .map(|s| s.shape.compute_aabb(&s.pose_in_base))
            .collect();
        Self {
            bvh: Bvh::from_leaves(BvhBuildStrategy::default(), &boxes),
            solids,
        }
    }

    /// Writes the frame payload of the camera of `header` (RGB rows, then little-endian u16
    /// depth rows) into `payload`, which must be `header.payload_len()` bytes, and the id of the
    /// object seen at each pixel (0: table or nothing) into `labels` when given (width x height).
    pub fn render(
        &self,
        header: &CameraFrameHeader,
        noise: &SensorNoise,
        payload: &mut [u8],
        mut labels: Option<&mut [u32]>,
    ) {
        let camera = PinholeCamera::of(header);
        let (w, h) = (header.width as usize, header.height as usize);
        let (rgb, depth) = payload.split_at_mut(w * h * 3);
        let origin = Vector::from(camera.camera_in_base.translation_m.map(|c| c as f32));
        let light = LIGHT.normalize();
        let mut rng = ChaCha8Rng::seed_from_u64(noise.seed);
        let mut depth_m = vec![0.0f32; w * h];
        for v in 0..h {
            for u in 0..w {
                let (_, d) = camera.ray(u as f64 + 0.5, v as f64 + 0.5);
                let dir = Vector::from(d.map(|c| c as f32));
                let i = v * w + u;
                let (colour, z, id) = match self.cast(&Ray::new(origin, dir)) {
                    Some((toi, normal, solid)) => {
                        let shade = AMBIENT + (1.0 - AMBIENT) * normal.dot(light).max(0.0);
                        // The ray's optical z is 1: its parameter is the depth.
                        let z = toi;
                        (
                            solid
                                .map_or(FLOOR_RGB, |s| s.rgb)
                                .map(|c| f32::from(c) * shade),
                            z,
                            { solid.map_or(0, |s| s.object_id) },
                        )
                    }
                    None => ([0.0; 3], 0.0, 0),
                };
                for (k, c) in colour.iter().enumerate() {
                    let c = c + noise.color_sigma * gaussian(&mut rng);
                    rgb[i * 3 + k] = c.round().clamp(0.0, 255.0) as u8;
                }
                let sigma = noise.depth_sigma_at_1m_m * z * z;
                depth_m[i] = if z > 0.0 {
                    z + sigma * gaussian(&mut rng)
                } else {
                    0.0
                };
                if let Some(l) = labels.as_deref_mut() {
                    l[i] = id;
                }
            }
        }
        drop_silhouettes(&mut depth_m, w, h, noise, &mut rng);
        for (i, z) in depth_m.iter().enumerate() {
            let units = (f64::from(*z) / header.depth_scale_m)
                .round()
                .clamp(0.0, f64::from(u16::MAX)) as u16;
            depth[i * 2..i * 2 + 2].copy_from_slice(&units.to_le_bytes());
        }
    }

    /// Nearest hit along `ray`: time of impact, outward normal, and the solid (`None`: floor).
    fn cast(&self, ray: &Ray) -> Option<(f32, Vector, Option<&Solid>)> {
        let best = self.bvh.cast_ray(ray, MAX_RANGE_M, |leaf, best| {
            let s = &self.solids[leaf as usize];
            s.shape.cast_ray(&s.pose_in_base, ray, best, true)
        });
        let object = best.and_then(|(leaf, toi)| {
            let s = &self.solids[leaf as usize];
            s.shape
                .cast_ray_and_get_normal(&s.pose_in_base, ray, toi + 1e-4, true)
                .map(|hit| (hit.time_of_impact, hit.normal, Some(s)))
        });
        let floor = (ray.dir.z < -1e-6)
            .then(|| (FLOOR_Z_M - ray.origin.z) / ray.dir.z)
            .filter(|t| *t > 0.0 && *t < MAX_RANGE_M)
            .map(|t| (t, Vector::Z, None));
        match (object, floor) {
            (Some(o), Some(f)) => Some(if o.0 <= f.0 { o } else { f }),
            (o, f) => o.or(f),
        }
    }
}

/// Stereo loses the far side of a depth step: each such pixel goes missing with the noise's
/// probability.
fn drop_silhouettes(
    depth_m: &mut [f32],
    w: usize,
    h: usize,
    noise: &SensorNoise,
    rng: &mut ChaCha8Rng,
) {
    if noise.silhouette_dropout <= 0.0 {
        return;
    }
    let step = noise.silhouette_step_m;
    let mut far = vec![false; w * h];
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            for j in [(u + 1 < w).then(|| i + 1), (v + 1 < h).then(|| i + w)]
                .into_iter()
                .flatten()
            {
                let (a, b) = (depth_m[i], depth_m[j]);
                if a > 0.0 && b > 0.0 && (a - b).abs() > step {
                    far[if a > b { i } else { j }] = true;
                }
            }
        }
    }
    for (z, far) in depth_m.iter_mut().zip(&far) {
        if *far && rng.random::<f32>() < noise.silhouette_dropout {
            *z = 0.0;
        }
    }
}

/// A standard normal sample (Box-Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f32 = rng.random::<f32>().max(1e-7);
    let u2: f32 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// Renders `scene` without noise into `payload` (see [`Renderer::render`]).
pub fn render(scene: &Scene, header: &CameraFrameHeader, payload: &mut [u8]) {
    Renderer::new(scene).render(header, &SensorNoise::NONE, payload, None);
}

#[cfg(test)]
mod tests {
    use super::*;
    use igrasp_config::Config;
    use shm_types::FrameView;

    #[test]
    fn objects_appear_where_the_camera_projects_them_at_the_right_depth() {
        let scene = Scene::default_scene().unwrap();
        let header = frame_header(&Config::defaults().unwrap().camera);
        let mut payload = vec![0; header.payload_len()];
        let mut labels = vec![0; header.width as usize * header.height as usize];
        Renderer::new(&scene).render(&header, &SensorNoise::NONE, &mut payload, Some(&mut labels));
        let view = FrameView::new(&header, &payload).unwrap();
        let camera = PinholeCamera::of(&header);
        for object in &scene.objects {
            let c = object.centre();
            let centre = [c.x as f64, c.y as f64, c.z as f64];
            let [u, v] = camera.project(centre).unwrap();
            let (u, v) = (u as u32, v as u32);
            assert_eq!(
                labels[(v * header.width + u) as usize],
                object.id,
                "{}",
                object.entry.name
            );
            let seen = view.rgb_at(u, v).unwrap();
            let dominant = |c: [u8; 3]| (0..3).max_by_key(|&k| c[k]).unwrap();
            assert_eq!(
                dominant(seen),
                dominant(object.entry.rgb[0]),
                "{} at ({u}, {v})",
                object.entry.name
            );
            // The surface seen is in front of the centre, by at most the object's half size.
            let centre_depth = camera.camera_in_base.inverse_transform_point(centre)[2];
            let seen = view.depth_m_at(u, v).unwrap();
            let half = f64::from(object.size_m.iter().copied().fold(0.0, f32::max)) / 2.0;
            assert!(
                seen < centre_depth && seen > centre_depth - half - 0.005,
                "{}: {seen} vs centre {centre_depth}",
                object.entry.name
            );
        }
    }

    #[test]
    fn sensor_noise_grows_with_depth_and_drops_silhouettes() {
        let scene = Scene::default_scene().unwrap();
        let header = frame_header(&Config::defaults().unwrap().camera);
        let renderer = Renderer::new(&scene);
        let mut clean = vec![0; header.payload_len()];
        let mut noisy = clean.clone();
        renderer.render(&header, &SensorNoise::NONE, &mut clean, None);
        renderer.render(&header, &SensorNoise::d415(3), &mut noisy, None);
        let (c, n) = (
            FrameView::new(&header, &clean).unwrap(),
            FrameView::new(&header, &noisy).unwrap(),
        );
        let (mut near, mut far) = ((0.0, 0), (0.0, 0));
        let mut dropped = 0;
        for v in 0..header.height {
            for u in 0..header.width {
                let (a, b) = (c.depth_m_at(u, v).unwrap(), n.depth_m_at(u, v).unwrap());
                if a > 0.0 && b == 0.0 {
                    dropped += 1;
                } else if a > 0.0 {
                    let bucket = if a < 0.9 {
                        &mut near
                    } else if a > 1.5 {
                        &mut far
                    } else {
                        continue;
                    };
                    bucket.0 += (a - b).powi(2);
                    bucket.1 += 1;
                }
            }
        }
        let rms = |(s, n): (f64, i32)| (s / f64::from(n)).sqrt();
        assert!(
            rms(far) > 2.0 * rms(near),
            "near {} far {}",
            rms(near),
            rms(far)
        );
        assert!(dropped > 100, "{dropped}");
    }
}
