//! Conversions to [`geo_types`] (feature `geo`), in GIS orientation: exterior
//! counter-clockwise, interiors clockwise, rings closed by repeating the first point.

use crate::{Polygon, Ring};

fn line_string(ring: &Ring) -> geo_types::LineString<f64> {
    let mut coords: Vec<geo_types::Coord<f64>> = ring
        .points
        .iter()
        .map(|p| geo_types::Coord { x: p.x, y: p.y })
        .collect();
    if let Some(&first) = coords.first() {
        coords.push(first);
    }
    geo_types::LineString::new(coords)
}

impl From<&Polygon> for geo_types::Polygon<f64> {
    fn from(p: &Polygon) -> Self {
        let gis = p.to_ccw_outer();
        geo_types::Polygon::new(
            line_string(&gis.outer),
            gis.holes.iter().map(line_string).collect(),
        )
    }
}

/// All polygons as one [`geo_types::MultiPolygon`] (GIS orientation).
pub fn to_multi_polygon(polygons: &[Polygon]) -> geo_types::MultiPolygon<f64> {
    geo_types::MultiPolygon::new(polygons.iter().map(geo_types::Polygon::from).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    #[test]
    fn orientation_and_closure() {
        let outer = Ring::new(vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(0.0, 4.0),
            DVec2::new(4.0, 4.0),
            DVec2::new(4.0, 0.0),
        ]);
        let hole = Ring::new(vec![
            DVec2::new(1.0, 1.0),
            DVec2::new(2.0, 1.0),
            DVec2::new(2.0, 2.0),
        ]);
        let p = Polygon {
            outer,
            holes: vec![hole],
        };
        let g = geo_types::Polygon::from(&p);
        let ext = &g.exterior().0;
        assert_eq!(ext.len(), 5);
        assert_eq!(ext[0], ext[4]);
        let shoelace = |c: &[geo_types::Coord<f64>]| {
            c.windows(2)
                .map(|w| w[0].x * w[1].y - w[1].x * w[0].y)
                .sum::<f64>()
                / 2.0
        };
        assert_eq!(shoelace(ext), 16.0);
        assert_eq!(shoelace(&g.interiors()[0].0), -0.5);
        assert_eq!(to_multi_polygon(&[p.clone(), p]).0.len(), 2);
    }
}
