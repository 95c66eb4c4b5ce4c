//! The board's tag bitmaps, taken from OpenCV's own tag36h11 dictionary (the AprilTag codes as
//! OpenCV's aruco module ships them), so rendered boards carry the real codes.

use opencv::core::{Mat, MatTraitConst};
use sonotrack_shared::board::{Board, TagFamily};

/// One bit per code cell, black border included: bit `row * n + col` is set where the tag is black.
#[derive(Clone, Debug)]
pub struct TagBitmaps {
    pub cells: u32,
    pub codes: Vec<u64>,
}

#[derive(Debug, thiserror::Error)]
pub enum TagError {
    #[error("OpenCV could not draw tag {id} of {family:?}: {source}")]
    OpenCv { family: TagFamily, id: u32, source: opencv::Error },
    #[error("board needs {needed} tags, the family has {available}")]
    TooMany { needed: u32, available: u32 },
}

impl TagBitmaps {
    /// The bitmaps of every tag on `board`.
    pub fn for_board(board: &Board) -> Result<Self, TagError> {
        let family = board.family;
        if board.tag_count() > family.code_count() {
            return Err(TagError::TooMany { needed: board.tag_count(), available: family.code_count() });
        }
        let dict_name = match family {
            TagFamily::Tag36h11 => opencv::aruco::PREDEFINED_DICTIONARY_NAME::DICT_APRILTAG_36h11,
        };
        let cells = family.cells_across_border();
        let err = |id: u32| move |source| TagError::OpenCv { family, id, source };
        let dict = opencv::aruco::get_predefined_dictionary(dict_name).map_err(err(0))?;
        let mut codes = Vec::with_capacity(board.tag_count() as usize);
        for id in 0..board.tag_count() {
            let mut img = Mat::default();
            // One pixel per cell, one-cell black border: exactly the 8x8 black-bordered square.
            opencv::aruco::draw_marker(&dict, id as i32, cells as i32, &mut img, 1).map_err(err(id))?;
            let mut code = 0u64;
            for r in 0..cells {
                for c in 0..cells {
                    let v = *img.at_2d::<u8>(r as i32, c as i32).map_err(err(id))?;
                    if v < 128 {
                        code |= 1 << (r * cells + c);
                    }
                }
            }
            codes.push(code);
        }
        Ok(TagBitmaps { cells, codes })
    }

    /// Whether cell `(col, row)` of tag `id` is black.
    #[inline]
    pub fn is_black(&self, id: u32, col: u32, row: u32) -> bool {
        self.codes[id as usize] >> (row * self.cells + col) & 1 == 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_have_a_black_border_and_are_distinct() {
        let t = TagBitmaps::for_board(&Board::default()).unwrap();
        assert_eq!(t.codes.len(), 225);
        for (id, _) in t.codes.iter().enumerate() {
            for k in 0..8 {
                assert!(t.is_black(id as u32, k, 0) && t.is_black(id as u32, k, 7));
                assert!(t.is_black(id as u32, 0, k) && t.is_black(id as u32, 7, k));
            }
        }
        let mut sorted = t.codes.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), 225);
        // Tag36h11 codes differ in at least 11 of their 36 data bits, in any rotation.
        let data = |c: u64| c & 0x007e_7e7e_7e7e_7e00;
        for i in 0..40 {
            for j in (i + 1)..40 {
                assert!((data(t.codes[i]) ^ data(t.codes[j])).count_ones() >= 11);
            }
        }
    }
}
