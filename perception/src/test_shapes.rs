//! Point sets the unit tests build scenes from.

/// The points of a disc on the 5 mm voxel grid, centred at `centre` (x, y) and lying at `z`
/// (a height over a plane z = 0, or a depth in front of the camera).
pub(crate) fn disc(centre: [f32; 2], radius: f32, z: f32) -> Vec<[f32; 3]> {
    let steps = (radius / 0.005) as i32;
    let mut pts = Vec::new();
    for i in -steps..=steps {
        for j in -steps..=steps {
            let (x, y) = (0.005 * i as f32, 0.005 * j as f32);
            if x * x + y * y <= radius * radius {
                pts.push([centre[0] + x, centre[1] + y, z]);
            }
        }
    }
    pts
}
