//! The occupancy grid type.

use mfnav_geom::{Point2, Pose2};

/// State of one grid cell, after thresholding (map_server's trinary mode).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cell {
    /// Known free space.
    Free,
    /// Known obstacle.
    Occupied,
    /// Never observed.
    Unknown,
}

/// A 2-D occupancy grid.
///
/// `cells[row * width + col]`, row 0 at the bottom (`origin.y`), as in
/// `nav_msgs/OccupancyGrid`. The origin is the pose of the lower-left corner
/// of cell (0, 0) in the map frame; like map_server, yaw is carried but
/// only a zero yaw is supported by the consumers.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    /// Cells per row.
    pub width: usize,
    /// Number of rows.
    pub height: usize,
    /// Edge length of a cell, metres.
    pub resolution: f64,
    /// Lower-left corner of cell (0, 0) in the map frame.
    pub origin: Pose2,
    /// Row-major cells, bottom row first.
    pub cells: Vec<Cell>,
}

impl OccupancyGrid {
    /// A grid of `width` x `height` cells, all `fill`.
    pub fn new(width: usize, height: usize, resolution: f64, origin: Pose2, fill: Cell) -> Self {
        Self {
            width,
            height,
            resolution,
            origin,
            cells: vec![fill; width * height],
        }
    }

    /// The cell containing map point `p`, or `None` outside the grid.
    pub fn cell_of(&self, p: Point2) -> Option<(usize, usize)> {
        let cx = ((p.x - self.origin.x) / self.resolution).floor();
        let cy = ((p.y - self.origin.y) / self.resolution).floor();
        if cx < 0.0 || cy < 0.0 || cx >= self.width as f64 || cy >= self.height as f64 {
            return None;
        }
        Some((cx as usize, cy as usize))
    }

    /// Centre of cell `(col, row)` in the map frame.
    pub fn cell_center(&self, col: usize, row: usize) -> Point2 {
        Point2::new(
            self.origin.x + (col as f64 + 0.5) * self.resolution,
            self.origin.y + (row as f64 + 0.5) * self.resolution,
        )
    }

    /// The cell at `(col, row)`; out of range is `Unknown`.
    pub fn get(&self, col: usize, row: usize) -> Cell {
        if col < self.width && row < self.height {
            self.cells[row * self.width + col]
        } else {
            Cell::Unknown
        }
    }

    /// Sets the cell at `(col, row)`; out of range is ignored.
    pub fn set(&mut self, col: usize, row: usize, value: Cell) {
        if col < self.width && row < self.height {
            self.cells[row * self.width + col] = value;
        }
    }

    /// The cell at map point `p`; outside the grid is `Unknown`.
    pub fn at(&self, p: Point2) -> Cell {
        self.cell_of(p)
            .map_or(Cell::Unknown, |(c, r)| self.get(c, r))
    }

    /// True when `p` is inside the grid on a free cell.
    pub fn is_free(&self, p: Point2) -> bool {
        self.at(p) == Cell::Free
    }

    /// Map-frame extent `(min, max)` of the grid.
    pub fn bounds(&self) -> (Point2, Point2) {
        let min = self.origin.position();
        let max = Point2::new(
            min.x + self.width as f64 * self.resolution,
            min.y + self.height as f64 * self.resolution,
        );
        (min, max)
    }
}
