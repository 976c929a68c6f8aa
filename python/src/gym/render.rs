//! The field drawn as an environment's frame (`render_mode="rgb_array"`).

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use shepherd::plot::{frame_rgb, Frame};

/// The field drawn as an RGB image (height, width, 3) uint8, +y up, as the figures: every
/// sheep, the targets (indices into `sheep`) and shepherds (M, 2) with their trails
/// ((T, K, 2) and (T, M, 2)), each goal (K, 2) with its stop radius; a team's agents labelled.
#[pyfunction]
#[pyo3(signature = (sheep, targets, shepherds, target_trails, shepherd_trails, goals, stop_radius, bounds, title, width=480, height=480))]
#[allow(clippy::too_many_arguments)]
pub fn render_frame<'py>(
    py: Python<'py>,
    sheep: PyReadonlyArray2<'py, f64>,
    targets: Vec<usize>,
    shepherds: PyReadonlyArray2<'py, f64>,
    target_trails: PyReadonlyArray3<'py, f64>,
    shepherd_trails: PyReadonlyArray3<'py, f64>,
    goals: PyReadonlyArray2<'py, f64>,
    stop_radius: f64,
    bounds: ((f64, f64), (f64, f64)),
    title: String,
    width: u32,
    height: u32,
) -> PyResult<Bound<'py, PyAny>> {
    let pts = |a: &PyReadonlyArray2<'py, f64>| -> Vec<[f64; 2]> {
        a.as_array()
            .rows()
            .into_iter()
            .map(|r| [r[0], r[1]])
            .collect()
    };
    // (T, A, 2) trails as one trail per agent.
    let trails = |a: &PyReadonlyArray3<'py, f64>| -> Vec<Vec<[f64; 2]>> {
        let a = a.as_array();
        (0..a.shape()[1])
            .map(|w| {
                (0..a.shape()[0])
                    .map(|t| [a[[t, w, 0]], a[[t, w, 1]]])
                    .collect()
            })
            .collect()
    };
    let sheep = pts(&sheep);
    if let Some(&i) = targets.iter().find(|&&i| i >= sheep.len()) {
        return Err(PyValueError::new_err(format!(
            "target {i} is not one of the {} sheep",
            sheep.len()
        )));
    }
    let frame = Frame {
        title,
        sheep,
        targets,
        shepherds: pts(&shepherds),
        target_trails: trails(&target_trails),
        shepherd_trails: trails(&shepherd_trails),
        goals: pts(&goals),
        stop_radius,
        bounds,
    };
    let rgb = frame_rgb(&frame, width, height).map_err(PyRuntimeError::new_err)?;
    Ok(PyArray1::from_vec(py, rgb)
        .reshape([height as usize, width as usize, 3])?
        .into_any())
}
