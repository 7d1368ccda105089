//! Table textures (src/gpu/table.rs, shaders/lib/table.wgsl): every row comes back bit for
//! bit, at the ends of image rows, in a last partial row, across layers and in a table of one
//! row, NaN and denormal float patterns included (a float format could canonicalise them).

use bounce::gpu::{TABLE_LAYER_ROWS, TABLE_ROW_WIDTH};
use bounce::harness::{read_table_rows, Rng};

use crate::common;

fn random_rows(count: usize, seed: u64) -> Vec<[u32; 4]> {
    let mut rng = Rng::new(seed);
    let special = [0xffff_ffff, 0x7fc0_0001, 0x0000_0001, 0x8000_0000];
    (0..count)
        .map(|i| {
            let mut row = [0u32; 4];
            for (k, word) in row.iter_mut().enumerate() {
                *word = if (i + k) % 5 == 0 {
                    special[(i + k) % special.len()]
                } else {
                    rng.next_u64() as u32
                };
            }
            row
        })
        .collect()
}

#[test]
fn every_row_reads_back_exactly() {
    let context = common::gpu();
    let width = TABLE_ROW_WIDTH as usize;
    let layer = TABLE_LAYER_ROWS as usize;
    let counts = [
        1,
        3,
        width - 1,
        width,
        width + 1,
        3 * width + 5,
        // A whole layer, one row into the next, and a third layer ending in a partial row.
        layer,
        layer + 1,
        2 * layer + 3 * width + 7,
    ];
    for (k, count) in counts.into_iter().enumerate() {
        let rows = random_rows(count, 40 + k as u64);
        let indices: Vec<u32> = (0..count as u32).collect();
        let read = read_table_rows(&context, &rows, &indices).unwrap();
        for (i, (got, want)) in read.iter().zip(&rows).enumerate() {
            assert_eq!(got, want, "table of {count} rows: row {i}");
        }
        // Out of order and repeated, as traversal reads them.
        let mut rng = Rng::new(7 + k as u64);
        let shuffled: Vec<u32> = (0..1000).map(|_| rng.below(count) as u32).collect();
        let read = read_table_rows(&context, &rows, &shuffled).unwrap();
        for (got, &i) in read.iter().zip(&shuffled) {
            assert_eq!(*got, rows[i as usize], "table of {count} rows: row {i}");
        }
    }
}

#[test]
fn an_empty_table_still_binds() {
    let context = common::gpu();
    let read = read_table_rows(&context, &[], &[0]).unwrap();
    assert_eq!(read, vec![[0; 4]]);
}
