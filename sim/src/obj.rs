//! Wavefront OBJ meshes, as the URDF's visual meshes are written: `v`, optional `vn`, and
//! polygonal `f` faces (fanned into triangles). Normals missing from the file are made flat.

use crate::error::{Error, FormatError, Location, Result};
use twinpick_files::read_text;

fn line_error(path: &Path, at: Location, reason: impl Into<String>) -> Error {
    FormatError::new(path, at, reason).into()
}
use crate::objects::Mesh;
use std::path::Path;

pub fn read_obj(path: &Path) -> Result<Mesh> {
    let text = read_text(path, "read mesh")?;
    let mut positions: Vec<[f32; 3]> = Vec::new();
    let mut normals: Vec<[f32; 3]> = Vec::new();
    let mut mesh = Mesh::default();
    for (n, line) in text.lines().enumerate() {
        let at = || Location::Line(n + 1);
        let mut words = line.split_whitespace();
        let numbers = |words: std::str::SplitWhitespace<'_>| -> Result<Vec<f32>> {
            words
                .map(|w| {
                    w.parse::<f32>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| {
                            line_error(path, at(), format!("expected a number, got {w:?}"))
                        })
                })
                .collect()
        };
        match words.next() {
            Some("v") => {
                let v = numbers(words)?;
                let [x, y, z] = v[..] else {
                    return Err(line_error(path, at(), "expected three coordinates"));
                };
                positions.push([x, y, z]);
            }
            Some("vn") => {
                let v = numbers(words)?;
                let [x, y, z] = v[..] else {
                    return Err(line_error(path, at(), "expected three components"));
                };
                normals.push([x, y, z]);
            }
            Some("f") => {
                let corners: Vec<(usize, Option<usize>)> = words
                    .map(|w| {
                        let mut parts = w.split('/');
                        let index = |s: Option<&str>, count: usize| -> Result<Option<usize>> {
                            match s {
                                None | Some("") => Ok(None),
                                Some(s) => {
                                    let i: i64 = s.parse().map_err(|_| {
                                        line_error(path, at(), format!("bad index {s:?}"))
                                    })?;
                                    let resolved = if i < 0 { count as i64 + i } else { i - 1 };
                                    if resolved < 0 || resolved as usize >= count {
                                        return Err(line_error(
                                            path,
                                            at(),
                                            format!("index {i} out of range"),
                                        ));
                                    }
                                    Ok(Some(resolved as usize))
                                }
                            }
                        };
                        let v = index(parts.next(), positions.len())?
                            .ok_or_else(|| line_error(path, at(), "face without a vertex index"))?;
                        let _texture = parts.next();
                        let vn = index(parts.next(), normals.len())?;
                        Ok((v, vn))
                    })
                    .collect::<Result<_>>()?;
                if corners.len() < 3 {
                    return Err(line_error(path, at(), "a face needs three corners"));
                }
                let p = |k: usize| positions[corners[k].0];
                let (a, b, c) = (p(0), p(1), p(2));
                let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                let flat = [
                    e1[1] * e2[2] - e1[2] * e2[1],
                    e1[2] * e2[0] - e1[0] * e2[2],
                    e1[0] * e2[1] - e1[1] * e2[0],
                ];
                let len = (flat[0] * flat[0] + flat[1] * flat[1] + flat[2] * flat[2])
                    .sqrt()
                    .max(1e-12);
                let flat = flat.map(|v| v / len);
                let base = mesh.positions.len() as u32;
                for &(v, vn) in &corners {
                    mesh.positions.push(positions[v]);
                    mesh.normals.push(vn.map_or(flat, |i| normals[i]));
                    mesh.uvs.push([positions[v][0], positions[v][2]]);
                }
                for k in 1..corners.len() as u32 - 1 {
                    mesh.triangles.push([base, base + k, base + k + 1]);
                }
            }
            _ => {}
        }
    }
    Ok(mesh)
}
