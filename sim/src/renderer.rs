//! Renders a [`Scene`] into an RGB-D frame by casting one ray per pixel centre.

use crate::scene::Scene;
use glam::Vec3;
use igrasp_config::CameraConfig;
use shm_types::{CameraFrameHeader, Intrinsics, PinholeCamera, Pose};

/// Height of the floor around the table, base frame, m.
const FLOOR_Z_M: f32 = -0.75;
const FLOOR_RGB: [u8; 3] = [90, 90, 95];
/// Direction towards the light, base frame (above, slightly in front).
const LIGHT: Vec3 = Vec3::new(0.3, 0.2, 1.0);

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

/// A hit: ray parameter (= depth, m), surface colour, surface normal.
struct Hit {
    depth_m: f32,
    rgb: [u8; 3],
    normal: Vec3,
}

/// Writes the frame payload (RGB rows, then little-endian u16 depth rows) of `scene` seen by the
/// camera of `header` into `payload`, which must be `header.payload_len()` bytes.
pub fn render(scene: &Scene, header: &CameraFrameHeader, payload: &mut [u8]) {
    let camera = PinholeCamera::of(header);
    let (w, h) = (header.width as usize, header.height as usize);
    let (rgb, depth) = payload.split_at_mut(w * h * 3);
    let origin = Vec3::from(camera.camera_in_base.translation_m.map(|c| c as f32));
    let light = LIGHT.normalize();
    for v in 0..h {
        for u in 0..w {
            let (_, d) = camera.ray(u as f64 + 0.5, v as f64 + 0.5);
            let dir = Vec3::from(d.map(|c| c as f32));
            let i = v * w + u;
            let (colour, depth_m) = match cast(scene, origin, dir) {
                Some(hit) => {
                    let shade = 0.55 + 0.45 * hit.normal.dot(light).abs();
                    (
                        hit.rgb
                            .map(|c| (f32::from(c) * shade).round().min(255.0) as u8),
                        hit.depth_m,
                    )
                }
                None => ([0, 0, 0], 0.0),
            };
            rgb[i * 3..i * 3 + 3].copy_from_slice(&colour);
            let units = (depth_m as f64 / header.depth_scale_m)
                .round()
                .clamp(0.0, f64::from(u16::MAX)) as u16;
            depth[i * 2..i * 2 + 2].copy_from_slice(&units.to_le_bytes());
        }
    }
}

fn cast(scene: &Scene, origin: Vec3, dir: Vec3) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    let mut consider = |hit: Hit| {
        if hit.depth_m > 0.0 && best.as_ref().is_none_or(|b| hit.depth_m < b.depth_m) {
            best = Some(hit);
        }
    };
    for object in &scene.objects {
        if let Some((t, normal)) = ray_box(origin, dir, object.min_corner(), object.max_corner()) {
            consider(Hit {
                depth_m: t,
                rgb: object.rgb,
                normal,
            });
        }
    }
    let (lo, hi) = scene.table_bounds();
    for (z, inside_table) in [(0.0, true), (FLOOR_Z_M, false)] {
        if dir.z.abs() < 1e-9 {
            continue;
        }
        let t = (z - origin.z) / dir.z;
        let p = origin + t * dir;
        let on_table = p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y;
        if on_table == inside_table {
            let rgb = if inside_table {
                scene.table.rgb
            } else {
                FLOOR_RGB
            };
            consider(Hit {
                depth_m: t,
                rgb,
                normal: Vec3::Z,
            });
        }
    }
    best
}

/// Slab test: entry parameter and outward normal of the face hit.
fn ray_box(origin: Vec3, dir: Vec3, lo: Vec3, hi: Vec3) -> Option<(f32, Vec3)> {
    let inv = dir.recip();
    let t0 = (lo - origin) * inv;
    let t1 = (hi - origin) * inv;
    let near = t0.min(t1);
    let far = t0.max(t1);
    let t_enter = near.max_element();
    let t_exit = far.min_element();
    if t_enter > t_exit || t_exit <= 0.0 {
        return None;
    }
    let axis = if t_enter == near.x {
        0
    } else if t_enter == near.y {
        1
    } else {
        2
    };
    let mut normal = Vec3::ZERO;
    normal[axis] = -dir[axis].signum();
    Some((t_enter, normal))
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
        render(&scene, &header, &mut payload);
        let view = FrameView::new(&header, &payload).unwrap();
        let camera = PinholeCamera::of(&header);
        for object in &scene.objects {
            let top = object.centre() + Vec3::new(0.0, 0.0, object.size_m[2] / 2.0);
            let top = [top.x as f64, top.y as f64, top.z as f64];
            let [u, v] = camera.project(top).unwrap();
            let (u, v) = (u as u32, v as u32);
            let seen = view.rgb_at(u, v).unwrap();
            let dominant = |c: [u8; 3]| (0..3).max_by_key(|&k| c[k]).unwrap();
            assert_eq!(
                dominant(seen),
                dominant(object.rgb),
                "{} {} at ({u}, {v})",
                object.color,
                object.name
            );
            let expected_depth = camera.camera_in_base.inverse_transform_point(top)[2];
            assert!(
                (view.depth_m_at(u, v).unwrap() - expected_depth).abs() < 0.01,
                "{}",
                object.name
            );
        }
    }
}
