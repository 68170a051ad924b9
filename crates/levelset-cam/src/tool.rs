//! Cutters, holders, poses and the bodies they sweep.

use std::str::FromStr;

use glam::DVec3;

use crate::CamError;

/// The shape of a cutter's end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CutterShape {
    /// Ball end: a hemisphere of the cutter's radius.
    Ball,
    /// Flat end: a disc.
    Flat,
    /// Bull nose: a flat end whose rim is rounded with `corner_radius` (mm, in (0, D/2)).
    BullNose {
        /// The corner radius r, world units.
        corner_radius: f64,
    },
}

/// A cutter: its end shape, diameter D and stick-out L (from the tip to the holder), world
/// units. The body is the cutter and its shank up to L at diameter D.
///
/// Parsed from `ball:D[:L]`, `flat:D[:L]` or `bull:D:r[:L]` (L defaults to 5·D):
///
/// ```
/// use levelset_cam::{Cutter, CutterShape};
/// let c: Cutter = "bull:10:2:40".parse()?;
/// assert_eq!(c.shape, CutterShape::BullNose { corner_radius: 2.0 });
/// assert_eq!((c.diameter, c.stick_out), (10.0, 40.0));
/// assert!("ball:6:2".parse::<Cutter>().is_err()); // stick-out shorter than the cutter
/// # Ok::<(), levelset_cam::CamError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cutter {
    /// End shape.
    pub shape: CutterShape,
    /// Diameter D, world units.
    pub diameter: f64,
    /// Stick-out L from the tip to the holder's face, world units.
    pub stick_out: f64,
}

impl Cutter {
    /// A cutter after checking its sizes: D finite and > 0, corner radius in (0, D/2] (D/2 is a
    /// ball; use [`CutterShape::Ball`]), L ≥ D (a stick-out shorter than the cutter's end has
    /// no shank).
    ///
    /// # Errors
    /// [`CamError::Invalid`] naming the size that is out of range.
    pub fn new(shape: CutterShape, diameter: f64, stick_out: f64) -> Result<Self, CamError> {
        if !(diameter.is_finite() && diameter > 0.0) {
            return Err(CamError::invalid(
                "cutter diameter",
                format!("must be finite and > 0 mm, got {diameter}"),
            ));
        }
        if let CutterShape::BullNose { corner_radius: r } = shape {
            if !(r.is_finite() && r > 0.0 && r < diameter / 2.0) {
                return Err(CamError::invalid(
                    "corner radius",
                    format!("must be in (0, D/2) = (0, {}) mm, got {r}", diameter / 2.0),
                ));
            }
        }
        if !(stick_out.is_finite() && stick_out >= diameter) {
            return Err(CamError::invalid(
                "stick-out",
                format!("must be finite and at least the diameter {diameter} mm, got {stick_out}"),
            ));
        }
        Ok(Self {
            shape,
            diameter,
            stick_out,
        })
    }

    /// Radius D/2, world units.
    pub fn radius(&self) -> f64 {
        self.diameter / 2.0
    }

    /// The body as rounded cylinders in the tool frame (t along the axis from the tip):
    /// - ball: points within D/2 of the segment [D/2, L − D/2] of the axis;
    /// - flat: the cylinder of radius D/2 over [0, L];
    /// - bull nose: the disc of radius D/2 − r at t = r grown by r (torus and bottom face), and
    ///   the cylinder of radius D/2 over [r, L].
    pub fn body(&self) -> Vec<RoundedCylinder> {
        let (r, l) = (self.radius(), self.stick_out);
        match self.shape {
            CutterShape::Ball => vec![RoundedCylinder::new(0.0, r, l - r, r)],
            CutterShape::Flat => vec![RoundedCylinder::new(r, 0.0, l, 0.0)],
            CutterShape::BullNose { corner_radius: c } => vec![
                RoundedCylinder::new(r - c, c, c, c),
                RoundedCylinder::new(r, c, l, 0.0),
            ],
        }
    }
}

fn number(spec: &str, what: &'static str, s: &str) -> Result<f64, CamError> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| CamError::invalid(what, format!("`{s}` in `{spec}` is not a number")))
}

impl FromStr for Cutter {
    type Err = CamError;

    fn from_str(spec: &str) -> Result<Self, CamError> {
        let parts: Vec<&str> = spec.split(':').collect();
        let bad = || {
            CamError::invalid(
                "tool",
                format!("`{spec}`: expected ball:D[:L], flat:D[:L] or bull:D:r[:L] (mm)"),
            )
        };
        let (shape, d, rest) = match (parts.first().copied(), parts.len()) {
            (Some("ball"), 2 | 3) => (
                CutterShape::Ball,
                number(spec, "cutter diameter", parts[1])?,
                &parts[2..],
            ),
            (Some("flat"), 2 | 3) => (
                CutterShape::Flat,
                number(spec, "cutter diameter", parts[1])?,
                &parts[2..],
            ),
            (Some("bull"), 3 | 4) => (
                CutterShape::BullNose {
                    corner_radius: number(spec, "corner radius", parts[2])?,
                },
                number(spec, "cutter diameter", parts[1])?,
                &parts[3..],
            ),
            _ => return Err(bad()),
        };
        let l = match rest.first() {
            Some(s) => number(spec, "stick-out", s)?,
            None => 5.0 * d,
        };
        Cutter::new(shape, d, l)
    }
}

/// A cylindrical tool holder of diameter D and height H (world units) whose bottom face sits
/// at the cutter's stick-out. Parsed from `D:H`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Holder {
    /// Diameter, world units.
    pub diameter: f64,
    /// Height along the axis, world units.
    pub height: f64,
}

impl Holder {
    /// A holder after checking that both sizes are finite and > 0.
    ///
    /// # Errors
    /// [`CamError::Invalid`] for a size that is not finite and positive.
    pub fn new(diameter: f64, height: f64) -> Result<Self, CamError> {
        for (name, v) in [("holder diameter", diameter), ("holder height", height)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CamError::invalid(
                    name,
                    format!("must be finite and > 0 mm, got {v}"),
                ));
            }
        }
        Ok(Self { diameter, height })
    }
}

impl FromStr for Holder {
    type Err = CamError;

    fn from_str(spec: &str) -> Result<Self, CamError> {
        let (d, h) = spec
            .split_once(':')
            .ok_or_else(|| CamError::invalid("holder", format!("`{spec}`: expected D:H (mm)")))?;
        Holder::new(
            number(spec, "holder diameter", d)?,
            number(spec, "holder height", h)?,
        )
    }
}

/// A cutter and, optionally, its holder: what collision checks test.
#[derive(Debug, Clone, PartialEq)]
pub struct CuttingTool {
    /// The cutter.
    pub cutter: Cutter,
    /// The holder, if it is to be checked.
    pub holder: Option<Holder>,
    body: Vec<RoundedCylinder>,
}

impl CuttingTool {
    /// A cutter with an optional holder.
    pub fn new(cutter: Cutter, holder: Option<Holder>) -> Self {
        Self {
            cutter,
            holder,
            body: cutter.body(),
        }
    }

    /// The cutter's body (see [`Cutter::body`]).
    pub fn body(&self) -> &[RoundedCylinder] {
        &self.body
    }

    /// The holder's body in the tool frame: a cylinder over [L, L + H].
    pub fn holder_body(&self) -> Option<RoundedCylinder> {
        self.holder.map(|h| {
            let l = self.cutter.stick_out;
            RoundedCylinder::new(h.diameter / 2.0, l, l + h.height, 0.0)
        })
    }

    /// The largest distance from the axis any part of the tool reaches, world units.
    pub fn max_radius(&self) -> f64 {
        self.holder
            .map_or(0.0, |h| h.diameter / 2.0)
            .max(self.cutter.radius())
    }

    /// The tool's length from the tip to the top of the holder (or the stick-out).
    pub fn length(&self) -> f64 {
        self.cutter.stick_out + self.holder.map_or(0.0, |h| h.height)
    }
}

/// A piece of a tool body in the tool frame: the points within `offset` of the solid
/// cylinder ("core") of radius `core_radius` around the axis over `t0 ≤ t ≤ t1` (t from the
/// tip, world units). A capsule has core radius 0; a plain cylinder has offset 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoundedCylinder {
    /// Core radius, world units (≥ 0).
    pub core_radius: f64,
    /// Lowest axial position of the core.
    pub t0: f64,
    /// Highest axial position of the core (≥ t0).
    pub t1: f64,
    /// How far the body extends beyond the core (≥ 0).
    pub offset: f64,
}

impl RoundedCylinder {
    /// A rounded cylinder (sizes assumed valid: callers build them from checked tools).
    pub fn new(core_radius: f64, t0: f64, t1: f64, offset: f64) -> Self {
        Self {
            core_radius,
            t0,
            t1,
            offset,
        }
    }
}

/// A tool pose: the tip (the tool's lowest point along its axis) and the unit axis from the
/// tip towards the spindle, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Tip position, world units.
    pub tip: DVec3,
    /// Unit axis towards the spindle.
    pub axis: DVec3,
}

impl Pose {
    /// A pose; the axis is normalized.
    ///
    /// # Errors
    /// [`CamError::Invalid`] for a non-finite tip or a zero or non-finite axis.
    pub fn new(tip: DVec3, axis: DVec3) -> Result<Self, CamError> {
        if !tip.is_finite() {
            return Err(CamError::invalid(
                "pose tip",
                format!("must be finite, got {tip}"),
            ));
        }
        let len = axis.length();
        if !(axis.is_finite() && len > 1e-12) {
            return Err(CamError::invalid(
                "pose axis",
                format!("must be finite and non-zero, got {axis}"),
            ));
        }
        Ok(Self {
            tip,
            axis: axis / len,
        })
    }

    /// The world point at axial position `t`, radius `rho` and angle `theta` of the tool frame
    /// (`u`, `v` span the plane normal to the axis).
    pub(crate) fn point(&self, frame: &(DVec3, DVec3), t: f64, rho: f64, theta: f64) -> DVec3 {
        let on_axis = self.tip + self.axis * t;
        if rho == 0.0 {
            return on_axis;
        }
        let (s, c) = theta.sin_cos();
        on_axis + (frame.0 * c + frame.1 * s) * rho
    }

    /// An orthonormal pair spanning the plane normal to the axis.
    pub(crate) fn frame(&self) -> (DVec3, DVec3) {
        let u = self.axis.any_orthonormal_vector();
        (u, self.axis.cross(u))
    }
}
