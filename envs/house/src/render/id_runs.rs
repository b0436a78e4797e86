//! The object-id buffer as a view keeps it between steps: runs of one id per row.
//!
//! Rendering writes ids per pixel into a dense buffer from the render pool (the one most recently freed, still in
//! cache); what a view needs afterwards, the object under a clicked pixel, is read from these runs. A 640x480
//! view holds a few thousand runs (tens of KB) instead of a 600 KB buffer per env that each frame would write
//! cold.

use super::raster::run_end;

/// Runs of equal ids, row by row.
#[derive(Debug, Clone, Default)]
pub struct IdRuns {
    width: usize,
    /// Index into `runs` of each row's first run, plus one past the last row's.
    row_starts: Vec<u32>,
    /// (first column, id) of each run; a run lasts until the next run of its row or the row's end.
    runs: Vec<(u32, u16)>,
}

impl IdRuns {
    /// Replaces the runs with those of a dense `width`-wide buffer.
    pub fn fill_from(&mut self, ids: &[u16], width: usize) {
        self.width = width;
        self.row_starts.clear();
        self.runs.clear();
        if width == 0 {
            return;
        }
        for row in ids.chunks_exact(width) {
            self.row_starts.push(self.runs.len() as u32);
            let mut x = 0;
            while x < row.len() {
                let id = row[x];
                self.runs.push((x as u32, id));
                x = run_end(row, x);
            }
        }
        self.row_starts.push(self.runs.len() as u32);
    }

    /// The id at a pixel (0 outside the buffer).
    pub fn get(&self, x: usize, y: usize) -> u16 {
        if x >= self.width || y + 1 >= self.row_starts.len() {
            return 0;
        }
        let row = &self.runs[self.row_starts[y] as usize..self.row_starts[y + 1] as usize];
        // The last run starting at or before x.
        let i = row.partition_point(|&(start, _)| start as usize <= x);
        i.checked_sub(1).map_or(0, |i| row[i].1)
    }

    /// The dense buffer again, row-major.
    pub fn to_dense(&self) -> Vec<u16> {
        let rows = self.row_starts.len().saturating_sub(1);
        let mut out = Vec::with_capacity(rows * self.width);
        for y in 0..rows {
            let row = &self.runs[self.row_starts[y] as usize..self.row_starts[y + 1] as usize];
            for (i, &(start, id)) in row.iter().enumerate() {
                let end = row.get(i + 1).map_or(self.width, |&(next, _)| next as usize);
                out.extend(std::iter::repeat_n(id, end - start as usize));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_give_back_every_pixel() {
        let (w, h) = (40, 3);
        let mut dense = vec![0u16; w * h];
        dense[5..30].fill(7); // one long run
        dense[w + 39] = 2; // a run on the last pixel of a row
        dense[2 * w..2 * w + 17].fill(3); // a run as long as a chunk and one more
        let mut runs = IdRuns::default();
        runs.fill_from(&dense, w);
        assert_eq!(runs.to_dense(), dense);
        for y in 0..h {
            for x in 0..w {
                assert_eq!(runs.get(x, y), dense[y * w + x], "({x}, {y})");
            }
        }
        assert_eq!(runs.get(w, 0), 0, "outside");
        assert_eq!(runs.get(0, h), 0, "outside");
    }
}
