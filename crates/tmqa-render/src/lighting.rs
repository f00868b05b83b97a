//! Lighting and material beyond the canonical conditions: the paper's robustness test
//! (section 5.5, "Robustness to changes in lighting and material") moves the light
//! horizontally and vertically, dims it, replaces it by a spot light from the front, and
//! renders glossy and metallic materials. [`Lighting::CANONICAL`] is the fixed Lambertian
//! setup of [`crate::CONDITIONS`], and renders under it are byte-identical to renders made
//! before these options existed. `docs/lighting.md` gives every formula.

use serde::Serialize;

use crate::CONDITIONS;

/// The canonical light's yaw and pitch (degrees, relative to the camera, see
/// [`Light::Directional`]): `CONDITIONS.light_direction_view` = (1, 1, 1)/sqrt(3) is
/// yaw atan2(1, 1) = 45 and pitch asin(1/sqrt(3)) = 35.26439.
pub const CANONICAL_LIGHT_YAW_DEGREES: f32 = 45.0;
pub const CANONICAL_LIGHT_PITCH_DEGREES: f32 = 35.26439;

/// The default spot cone: the reference's bounding sphere, framed to fill the field of view,
/// subtends half the vertical field of view (15 degrees) from the eye, so the default spot
/// from the eye lights the middle fully and fades to nothing at the sphere's outline.
pub const SPOT_ANGLE_DEGREES: f32 = 15.0;
pub const SPOT_FALLOFF: f32 = 0.5;

/// The roughness below which the metallic-roughness highlight of a point light gets narrower
/// than a pixel of a 1920 x 1080 render (aliasing that MSAA does not remove).
pub const MIN_ROUGHNESS: f32 = 0.05;

/// Where the light comes from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Light {
    /// A directional light fixed to the camera. The direction towards the light, in camera
    /// space (x right, y up, z towards the viewer), is
    /// (sin(yaw) cos(pitch), sin(pitch), cos(yaw) cos(pitch)): yaw 0, pitch 0 lights from
    /// the eye (front lighting), yaw 90 from the right, pitch 90 from above.
    Directional {
        yaw_degrees: f32,
        pitch_degrees: f32,
    },
    /// A spot light aimed at the reference's centre.
    Spot(Spot),
}

/// A spot light (the cone of glTF's `KHR_lights_punctual`, with its inverse-square falloff
/// normalised so that the nearest point of the reference's bounding sphere receives the
/// canonical light's irradiance: no point is lit more than by the canonical light).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Spot {
    /// Position relative to the reference's centre, in camera axes and units of the
    /// reference's bounding radius (so it must lie outside the unit sphere); `None` is the
    /// eye, (0, 0, camera distance).
    pub position: Option<[f32; 3]>,
    /// Half-angle of the cone, degrees in (0, 90).
    pub angle_degrees: f32,
    /// Fraction of the half-angle over which the light fades, in [0, 1]: full inside
    /// angle x (1 - falloff), nothing outside angle, smooth (squared linear) between.
    pub falloff: f32,
}

/// How a surface reflects.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "model", rename_all = "kebab-case")]
pub enum Surface {
    /// Lambertian: radiance = albedo x (ambient + diffuse x intensity x max(0, n.l)).
    Lambert,
    /// glTF 2.0's metallic-roughness BRDF (Cook-Torrance with the GGX distribution, the
    /// Smith-GGX visibility and Schlick's Fresnel; glTF 2.0 specification, Appendix B).
    MetallicRoughness { roughness: f32, metallic: f32 },
}

impl Surface {
    /// The paper's glossy material: Unity's standard (PBR) shader with glossiness 0.8 and
    /// metallic 0 (section 5.5). Unity's glossiness is one minus the perceptual roughness,
    /// which is glTF's roughness (both square it into the GGX alpha).
    pub const GLOSSY: Surface = Surface::MetallicRoughness {
        roughness: 0.2,
        metallic: 0.0,
    };
    /// The paper's metallic material: glossiness 0.6, metallic 0.8.
    pub const METALLIC: Surface = Surface::MetallicRoughness {
        roughness: 0.4,
        metallic: 0.8,
    };
}

/// The light and material of a render.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Lighting {
    pub light: Light,
    /// Factor on the light (its diffuse and specular parts; the ambient term is kept):
    /// 1 is the canonical light, less dims it.
    pub intensity: f32,
    pub surface: Surface,
}

impl Default for Lighting {
    fn default() -> Self {
        Self::CANONICAL
    }
}

impl Lighting {
    /// The canonical conditions of [`crate::CONDITIONS`]: Lambertian, one directional light
    /// from the top right.
    pub const CANONICAL: Lighting = Lighting {
        light: Light::Directional {
            yaw_degrees: CANONICAL_LIGHT_YAW_DEGREES,
            pitch_degrees: CANONICAL_LIGHT_PITCH_DEGREES,
        },
        intensity: 1.0,
        surface: Surface::Lambert,
    };

    pub fn is_canonical(&self) -> bool {
        *self == Self::CANONICAL
    }

    /// Checks every parameter's range; the message names the parameter.
    pub fn validate(&self) -> Result<(), String> {
        let finite = |name: &str, x: f32| {
            if x.is_finite() {
                Ok(())
            } else {
                Err(format!("{name} {x} is not finite"))
            }
        };
        let within = |name: &str, x: f32, lo: f32, hi: f32| {
            finite(name, x)?;
            if (lo..=hi).contains(&x) {
                Ok(())
            } else {
                Err(format!("{name} {x} is outside {lo}..{hi}"))
            }
        };
        within("light intensity", self.intensity, 0.0, 1.0)?;
        match self.light {
            Light::Directional {
                yaw_degrees,
                pitch_degrees,
            } => {
                within("light yaw", yaw_degrees, -180.0, 180.0)?;
                within("light pitch", pitch_degrees, -90.0, 90.0)?;
            }
            Light::Spot(spot) => {
                if let Some(p) = spot.position {
                    for x in p {
                        finite("spot position coordinate", x)?;
                    }
                    let r = p.iter().map(|x| x * x).sum::<f32>().sqrt();
                    if r <= 1.0 {
                        return Err(format!(
                            "spot position {p:?} is {r} reference radii from the centre: it must lie outside the bounding sphere (> 1)"
                        ));
                    }
                }
                finite("spot angle", spot.angle_degrees)?;
                if !(spot.angle_degrees > 0.0 && spot.angle_degrees < 90.0) {
                    return Err(format!(
                        "spot angle {} is outside 0..90 degrees (exclusive)",
                        spot.angle_degrees
                    ));
                }
                within("spot falloff", spot.falloff, 0.0, 1.0)?;
            }
        }
        if let Surface::MetallicRoughness {
            roughness,
            metallic,
        } = self.surface
        {
            within("roughness", roughness, MIN_ROUGHNESS, 1.0)?;
            within("metallic", metallic, 0.0, 1.0)?;
        }
        Ok(())
    }

    /// The direction towards the light in camera space, at the reference's centre for a
    /// spot; `camera_distance` is the eye's distance from that centre. The canonical angles
    /// give `CONDITIONS.light_direction_view` exactly.
    pub fn direction_view(&self, camera_distance: f32) -> [f32; 3] {
        match self.light {
            Light::Directional {
                yaw_degrees,
                pitch_degrees,
            } => direction_of(yaw_degrees, pitch_degrees),
            Light::Spot(spot) => {
                let p = spot_offset(spot, camera_distance);
                let r = p.iter().map(|x| x * x).sum::<f32>().sqrt();
                p.map(|x| x / r)
            }
        }
    }

    /// A compact, comma-free description for the scores table's `metric` column (so that
    /// scores made under other conditions are never mixed with the canonical ones); `None`
    /// for the canonical conditions.
    pub fn tag(&self) -> Option<String> {
        if self.is_canonical() {
            return None;
        }
        let mut parts = Vec::new();
        match self.light {
            Light::Directional {
                yaw_degrees,
                pitch_degrees,
            } => parts.push(format!(
                "light-yaw={yaw_degrees} light-pitch={pitch_degrees}"
            )),
            Light::Spot(spot) => {
                let at = spot
                    .position
                    .map_or("eye".to_owned(), |p| format!("{}:{}:{}", p[0], p[1], p[2]));
                parts.push(format!(
                    "spot={at} spot-angle={} spot-falloff={}",
                    spot.angle_degrees, spot.falloff
                ));
            }
        }
        if self.intensity != 1.0 {
            parts.push(format!("light-intensity={}", self.intensity));
        }
        if let Surface::MetallicRoughness {
            roughness,
            metallic,
        } = self.surface
        {
            parts.push(format!("roughness={roughness} metallic={metallic}"));
        }
        Some(format!("[{}]", parts.join(" ")))
    }
}

/// (sin(yaw) cos(pitch), sin(pitch), cos(yaw) cos(pitch)), the canonical angles mapped to
/// the canonical vector exactly.
fn direction_of(yaw_degrees: f32, pitch_degrees: f32) -> [f32; 3] {
    if (yaw_degrees, pitch_degrees) == (CANONICAL_LIGHT_YAW_DEGREES, CANONICAL_LIGHT_PITCH_DEGREES)
    {
        return CONDITIONS.light_direction_view;
    }
    let (yaw, pitch) = (yaw_degrees.to_radians(), pitch_degrees.to_radians());
    [
        yaw.sin() * pitch.cos(),
        pitch.sin(),
        yaw.cos() * pitch.cos(),
    ]
}

/// The spot's position relative to the reference's centre (camera axes, reference radii).
fn spot_offset(spot: Spot, camera_distance: f32) -> [f32; 3] {
    spot.position.unwrap_or([0.0, 0.0, camera_distance])
}

/// What the shader needs of a [`Lighting`] for one camera.
pub(crate) struct ShaderLighting {
    /// xyz: direction towards a directional light; w: 1 for a spot light.
    pub light: [f32; 4],
    /// The light's diffuse factor (diffuse x intensity).
    pub diffuse: f32,
    /// 1 for the metallic-roughness BRDF.
    pub surface_model: f32,
    /// xyz: spot position in camera space; w: cosine of the cone's half-angle.
    pub spot_position: [f32; 4],
    /// xyz: spot axis (unit, camera space); w: cosine of the fully lit inner half-angle.
    pub spot_axis: [f32; 4],
    /// x: roughness, y: metallic, z: the spot's distance to the nearest point of the
    /// reference's bounding sphere (where it gives the canonical irradiance).
    pub surface: [f32; 4],
}

impl Lighting {
    /// The shader's parameters for a camera at `camera_distance` from the reference's
    /// centre, which is at (0, 0, -camera_distance) in camera space.
    pub(crate) fn shader(&self, camera_distance: f32) -> ShaderLighting {
        let [lx, ly, lz] = self.direction_view(camera_distance);
        let (mut spot_position, mut spot_axis, mut nearest) = ([0.0; 4], [0.0; 4], 0.0);
        if let Light::Spot(spot) = self.light {
            let p = spot_offset(spot, camera_distance);
            let r = p.iter().map(|x| x * x).sum::<f32>().sqrt();
            let outer = spot.angle_degrees.to_radians();
            let inner = outer * (1.0 - spot.falloff);
            spot_position = [p[0], p[1], p[2] - camera_distance, outer.cos()];
            spot_axis = [-p[0] / r, -p[1] / r, -p[2] / r, inner.cos()];
            nearest = r - 1.0;
        }
        let (surface_model, roughness, metallic) = match self.surface {
            Surface::Lambert => (0.0, 0.0, 0.0),
            Surface::MetallicRoughness {
                roughness,
                metallic,
            } => (1.0, roughness, metallic),
        };
        ShaderLighting {
            light: [
                lx,
                ly,
                lz,
                if matches!(self.light, Light::Spot(_)) {
                    1.0
                } else {
                    0.0
                },
            ],
            diffuse: CONDITIONS.diffuse * self.intensity,
            surface_model,
            spot_position,
            spot_axis,
            surface: [roughness, metallic, nearest, 0.0],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_angles_are_the_canonical_vector() {
        let exact = CONDITIONS.light_direction_view;
        // The formula itself, off the exact shortcut, lands on the same vector.
        let (yaw, pitch) = (
            CANONICAL_LIGHT_YAW_DEGREES.to_radians(),
            CANONICAL_LIGHT_PITCH_DEGREES.to_radians(),
        );
        let formula = [
            yaw.sin() * pitch.cos(),
            pitch.sin(),
            yaw.cos() * pitch.cos(),
        ];
        for k in 0..3 {
            assert!(
                (formula[k] - exact[k]).abs() < 1e-6,
                "{formula:?} vs {exact:?}"
            );
        }
        assert_eq!(Lighting::CANONICAL.direction_view(3.0), exact);
        assert!(Lighting::CANONICAL.tag().is_none());
    }

    #[test]
    fn angles_point_where_documented() {
        let at = |yaw, pitch| direction_of(yaw, pitch).map(|x| (x * 1e5).round() / 1e5);
        assert_eq!(at(0.0, 0.0), [0.0, 0.0, 1.0], "front");
        assert_eq!(at(90.0, 0.0), [1.0, 0.0, 0.0], "right");
        assert_eq!(at(-90.0, 0.0), [-1.0, 0.0, 0.0], "left");
        assert_eq!(at(0.0, 90.0), [0.0, 1.0, 0.0], "above");
    }

    #[test]
    fn default_spot_sits_at_the_eye_aimed_at_the_centre() {
        let spot = Lighting {
            light: Light::Spot(Spot {
                position: None,
                angle_degrees: 20.0,
                falloff: 0.5,
            }),
            ..Lighting::CANONICAL
        };
        let s = spot.shader(4.0);
        assert_eq!(&s.spot_position[..3], &[0.0, 0.0, 0.0]);
        assert_eq!(&s.spot_axis[..3], &[0.0, 0.0, -1.0]);
        assert_eq!(
            s.surface[2], 3.0,
            "the sphere's front is 3 radii from the eye"
        );
        assert!((s.spot_position[3] - 20f32.to_radians().cos()).abs() < 1e-7);
        assert!((s.spot_axis[3] - 10f32.to_radians().cos()).abs() < 1e-7);
        assert_eq!(spot.direction_view(4.0), [0.0, 0.0, 1.0]);
    }

    #[test]
    fn bad_values_are_named() {
        let bad = |l: Lighting| l.validate().unwrap_err();
        let dimmed = |intensity| Lighting {
            intensity,
            ..Lighting::CANONICAL
        };
        assert!(bad(dimmed(1.5)).contains("light intensity 1.5"));
        assert!(bad(dimmed(f32::NAN)).contains("not finite"));
        let inside = Lighting {
            light: Light::Spot(Spot {
                position: Some([0.0, 0.5, 0.5]),
                angle_degrees: 10.0,
                falloff: 0.0,
            }),
            ..Lighting::CANONICAL
        };
        assert!(bad(inside).contains("outside the bounding sphere"));
        let smooth = Lighting {
            surface: Surface::MetallicRoughness {
                roughness: 0.01,
                metallic: 0.0,
            },
            ..Lighting::CANONICAL
        };
        assert!(bad(smooth).contains("roughness 0.01"));
        assert!(Lighting {
            surface: Surface::METALLIC,
            ..Lighting::CANONICAL
        }
        .validate()
        .is_ok());
    }

    #[test]
    fn tags_are_comma_free_and_distinct() {
        let a = Lighting {
            surface: Surface::GLOSSY,
            ..Lighting::CANONICAL
        };
        let b = Lighting {
            light: Light::Spot(Spot {
                position: Some([1.0, 2.0, 3.0]),
                angle_degrees: 15.0,
                falloff: 0.5,
            }),
            intensity: 0.5,
            ..Lighting::CANONICAL
        };
        let (ta, tb) = (a.tag().unwrap(), b.tag().unwrap());
        assert!(!ta.contains(',') && !tb.contains(','));
        assert_ne!(ta, tb);
        assert_eq!(
            tb,
            "[spot=1:2:3 spot-angle=15 spot-falloff=0.5 light-intensity=0.5]"
        );
    }
}
