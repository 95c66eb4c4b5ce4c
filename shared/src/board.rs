//! The AprilTag board: which tag sits where, and the 3-D corners of every tag in the board frame.
//!
//! Board frame (DESIGN.md): origin at the outer black corner of tag 0, x along tag columns, y along
//! tag rows, z = x cross y (into the board). Tag `id = row * cols + col`. A tag's size is the edge of
//! its black border; tags are `gap` apart (white). Corners are listed top-left, top-right,
//! bottom-right, bottom-left as seen looking along +z (x right, y down), the order OpenCV's aruco
//! module reports; a different board is data in the calibration file, not code.

use nalgebra::Point3;

/// The tag families a board may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "std", serde(rename_all = "lowercase"))]
pub enum TagFamily {
    /// 6x6 data bits inside a one-bit black border (8x8 cells edge to edge), 587 codes.
    Tag36h11,
}

impl TagFamily {
    /// Cells along one edge of the black square, border included.
    pub const fn cells_across_border(self) -> u32 {
        match self {
            TagFamily::Tag36h11 => 8,
        }
    }
    /// How many distinct codes the family has.
    pub const fn code_count(self) -> u32 {
        match self {
            TagFamily::Tag36h11 => 587,
        }
    }
}

/// A planar grid of tags.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Board {
    pub rows: u32,
    pub cols: u32,
    /// Edge of a tag's black border, mm.
    pub tag_size_mm: f64,
    /// White space between neighbouring tags' black borders, mm.
    pub gap_mm: f64,
    pub family: TagFamily,
}

impl Default for Board {
    /// The sonotrack board: 15x15 tag36h11, 40 mm tags, 10 mm gaps.
    fn default() -> Self {
        Board { rows: 15, cols: 15, tag_size_mm: 40.0, gap_mm: 10.0, family: TagFamily::Tag36h11 }
    }
}

impl Board {
    pub fn tag_count(&self) -> u32 {
        self.rows * self.cols
    }

    /// Distance from one tag's origin to the next, mm.
    pub fn pitch_mm(&self) -> f64 {
        self.tag_size_mm + self.gap_mm
    }

    /// Size of one code cell (bit), mm.
    pub fn cell_mm(&self) -> f64 {
        self.tag_size_mm / self.family.cells_across_border() as f64
    }

    /// Outer extent of the printed tags (black to black), mm along x and y.
    pub fn extent_mm(&self) -> (f64, f64) {
        (self.cols as f64 * self.pitch_mm() - self.gap_mm, self.rows as f64 * self.pitch_mm() - self.gap_mm)
    }

    /// `(row, col)` of a tag id, or `None` when the board has no such tag.
    pub fn position_of(&self, id: u32) -> Option<(u32, u32)> {
        (id < self.tag_count()).then(|| (id / self.cols, id % self.cols))
    }

    /// The four outer corners of a tag's black border in the board frame (z = 0), in the order
    /// top-left, top-right, bottom-right, bottom-left.
    pub fn tag_corners(&self, id: u32) -> Option<[Point3<f64>; 4]> {
        let (row, col) = self.position_of(id)?;
        let x0 = col as f64 * self.pitch_mm();
        let y0 = row as f64 * self.pitch_mm();
        let s = self.tag_size_mm;
        Some([Point3::new(x0, y0, 0.0), Point3::new(x0 + s, y0, 0.0), Point3::new(x0 + s, y0 + s, 0.0), Point3::new(x0, y0 + s, 0.0)])
    }

    /// The tag under board point `(x, y)` and the cell within it, `(id, cell_col, cell_row)` with
    /// cells counted 0..cells_across_border from the tag's top-left; `None` on the white gaps and off the board.
    pub fn cell_at(&self, x: f64, y: f64) -> Option<(u32, u32, u32)> {
        if x < 0.0 || y < 0.0 {
            return None;
        }
        let pitch = self.pitch_mm();
        let col = (x / pitch) as u32;
        let row = (y / pitch) as u32;
        if col >= self.cols || row >= self.rows {
            return None;
        }
        let u = x - col as f64 * pitch;
        let v = y - row as f64 * pitch;
        if u >= self.tag_size_mm || v >= self.tag_size_mm {
            return None;
        }
        let cell = self.cell_mm();
        Some((row * self.cols + col, (u / cell) as u32, (v / cell) as u32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_board_geometry() {
        let b = Board::default();
        assert_eq!(b.tag_count(), 225);
        assert_eq!(b.extent_mm(), (740.0, 740.0));
        assert_eq!(b.cell_mm(), 5.0);
        let c = b.tag_corners(0).unwrap();
        assert_eq!(c[0], Point3::new(0.0, 0.0, 0.0));
        assert_eq!(c[2], Point3::new(40.0, 40.0, 0.0));
        // id = row * 15 + col: tag 17 is row 1, col 2.
        let c = b.tag_corners(17).unwrap();
        assert_eq!(c[0], Point3::new(100.0, 50.0, 0.0));
        assert_eq!(c[1], Point3::new(140.0, 50.0, 0.0));
        assert_eq!(c[3], Point3::new(100.0, 90.0, 0.0));
        assert!(b.tag_corners(225).is_none());
    }

    #[test]
    fn cells_and_gaps() {
        let b = Board::default();
        assert_eq!(b.cell_at(2.0, 2.0), Some((0, 0, 0)));
        assert_eq!(b.cell_at(39.9, 0.1), Some((0, 7, 0)));
        assert_eq!(b.cell_at(45.0, 10.0), None); // gap
        assert_eq!(b.cell_at(102.0, 88.0), Some((17, 0, 7)));
        assert_eq!(b.cell_at(-0.1, 3.0), None);
        assert_eq!(b.cell_at(745.0, 3.0), None);
    }
}
