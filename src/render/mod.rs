//! Answers as files a planner opens: CSV tables for spreadsheets and dashboards, SVG charts for
//! reports. Both are pure functions of their input, so the same answer always gives the same
//! bytes. Nothing here knows about HTTP or about the co-design; callers turn their answers into
//! a [`Table`] (a study's as a [`StudyTable`], wide or long) or a [`Chart`].

mod chart;
mod csv;
mod study_table;

pub use chart::{Chart, Heatmap, Marker, RenderError, Series, render_chart, render_heatmap};
pub use csv::{Table, number};
pub use study_table::{Layout, StudyTable};
