//! A study's grid: the parameters it varies, every point of their grid, and the validated
//! co-design problem of each point and series.

use super::{Axis, Edit};
use crate::solve::CodesignInput;

/// A parameter of a study with its values.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyAxis {
    /// The parameter as the request names it.
    pub name: String,
    /// Where the request gives it (`sweep`, `sweep.parameters[1]`).
    pub field: String,
    /// What it changes.
    pub edit: Edit,
    /// Its values.
    pub axis: Axis,
}

/// Every point of the grid of `axes` (the first outermost), as indices into each axis.
pub fn grid(axes: &[StudyAxis]) -> Vec<Vec<usize>> {
    let mut points = vec![vec![]];
    for a in axes {
        points = points
            .into_iter()
            .flat_map(|p| {
                (0..a.axis.len()).map(move |j| {
                    let mut q = p.clone();
                    q.push(j);
                    q
                })
            })
            .collect();
    }
    points
}

/// The validated requests of a study.
pub struct Planned {
    /// Each point's indices into the axes.
    pub points: Vec<Vec<usize>>,
    /// The inputs, point by point, series by series within a point.
    pub inputs: Vec<CodesignInput>,
}
