//! The rows' columns sent as chunks: each entity's buffered values (scalars, transforms,
//! arrows) built straight into rerun's arrow columns, on the shared time columns, with
//! consecutive row ids.

use super::RrdStream;
use crate::format::record::format::{SIM_TIME, STEP};
use crate::format::record::{one_line, RecordError};
use rerun::components::{Position3D, RotationQuat, Translation3D, Vector3D};
use rerun::external::arrow::array::{
    Array as _, FixedSizeBinaryArray, FixedSizeListArray, Float32Array, Float64Array, ListArray,
};
use rerun::external::arrow::buffer::{Buffer, OffsetBuffer};
use rerun::external::arrow::datatypes::{DataType, Field};
use rerun::external::nohash_hasher::IntMap;
use rerun::log::{Chunk, ChunkComponents, ChunkId, RowId};
use rerun::{
    Arrows3D, EntityPath, InstancePoses3D, RecordingStream, Scalars, TimeColumn, TimelineName,
    Transform3D,
};
use std::path::PathBuf;
use std::sync::Arc;

/// A list column of one fixed-size list per row (a translation, a quaternion, …) from the
/// rows' flattened `f32` components, in the arrow type rerun gives component `C`.
fn fixed_list_column<C: rerun::Loggable>(
    values: Vec<f32>,
    offsets: &OffsetBuffer<i32>,
) -> ListArray {
    let DataType::FixedSizeList(item, size) = C::arrow_datatype() else {
        unreachable!("rerun's translation and quaternion are fixed-size lists of f32")
    };
    let inner = FixedSizeListArray::new(item, size, Arc::new(Float32Array::from(values)), None);
    ListArray::new(
        Arc::new(Field::new_list_field(inner.data_type().clone(), true)),
        offsets.clone(),
        Arc::new(inner),
        None,
    )
}

/// Row ids for the chunks of one send: consecutive ids counting up from one fresh id, as
/// rerun numbers the rows of a chunk, built as the big-endian bytes rerun stores (one
/// allocation for all the chunks, each a slice of it).
struct RowIds {
    all: FixedSizeBinaryArray,
    rows: usize,
    next: usize,
}

impl RowIds {
    fn new(rows: usize, chunks: usize) -> Self {
        let first = RowId::new().as_tuid().as_u128();
        let mut bytes = Vec::with_capacity(16 * rows * chunks);
        for k in 0..(rows * chunks) as u128 {
            bytes.extend_from_slice(&(first + k).to_be_bytes());
        }
        RowIds {
            all: FixedSizeBinaryArray::new(16, Buffer::from_vec(bytes), None),
            rows,
            next: 0,
        }
    }

    fn next_chunk(&mut self) -> FixedSizeBinaryArray {
        let ids = self.all.slice(self.next * self.rows, self.rows);
        self.next += 1;
        ids
    }
}

/// What every chunk of one send shares: the recording, the time columns, the row ids to
/// hand out, and the name errors give.
struct Chunks {
    rec: RecordingStream,
    timelines: IntMap<TimelineName, TimeColumn>,
    row_ids: RowIds,
    name: PathBuf,
}

impl Chunks {
    /// Sends `components` as the next chunk of `entity`.
    fn send(
        &mut self,
        entity: &EntityPath,
        components: ChunkComponents,
    ) -> Result<(), RecordError> {
        Chunk::new(
            ChunkId::new(),
            entity.clone(),
            // Rows are pushed in time order and get increasing ids: sorted as built.
            Some(true),
            self.row_ids.next_chunk(),
            self.timelines.clone(),
            components,
        )
        .map(|c| self.rec.send_chunk(c))
        .map_err(|e| RecordError::Rerun {
            path: self.name.clone(),
            message: one_line(e),
        })
    }
}

impl RrdStream {
    /// Sends the buffered rows as one chunk per entity.
    pub(super) fn send(&mut self) -> Result<(), RecordError> {
        let n = self.steps.len();
        if n == 0 {
            return Ok(());
        }
        let rec = self.rec().clone();
        let timelines = self.time_columns()?;
        let rows = n;
        // Every column is built straight from its buffer (no copy, no per-value conversion),
        // and all entities share the list offsets: one value per row.
        let offsets = OffsetBuffer::<i32>::from_lengths(std::iter::repeat_n(1, n));
        let mut chunks = Chunks {
            rec,
            timelines,
            row_ids: RowIds::new(
                n,
                self.series.len()
                    + self.moving.len()
                    + self.arrows.len()
                    + self.mesh_translations.len(),
            ),
            name: self.name.clone(),
        };
        self.send_scalars(&mut chunks, &offsets, rows)?;
        self.send_transforms(&mut chunks, &offsets, rows)?;
        self.send_arrows(&mut chunks, &offsets, rows)?;
        self.send_mesh_instances(&mut chunks, n)
    }

    /// One chunk per moving mesh group: each row's instance translations and rotations.
    fn send_mesh_instances(&mut self, chunks: &mut Chunks, n: usize) -> Result<(), RecordError> {
        let (translations, quaternions) = (
            InstancePoses3D::descriptor_translations(),
            InstancePoses3D::descriptor_quaternions(),
        );
        let moving = self.meshes.iter().filter(|g| g.moves());
        for ((g, t), q) in moving
            .zip(&mut self.mesh_translations)
            .zip(&mut self.mesh_rotations)
        {
            let per_row = g.instances.len();
            let offsets = OffsetBuffer::<i32>::from_lengths(std::iter::repeat_n(per_row, n));
            let (t, q) = (std::mem::take(t), std::mem::take(q));
            let components = [
                (
                    translations.clone(),
                    fixed_list_column::<Translation3D>(t, &offsets),
                ),
                (
                    quaternions.clone(),
                    fixed_list_column::<RotationQuat>(q, &offsets),
                ),
            ];
            chunks.send(&g.entity, components.into_iter().collect())?;
        }
        Ok(())
    }

    /// One chunk per series; its buffer is replaced by an empty one of `rows` capacity.
    fn send_scalars(
        &mut self,
        chunks: &mut Chunks,
        offsets: &OffsetBuffer<i32>,
        rows: usize,
    ) -> Result<(), RecordError> {
        let scalars = Scalars::descriptor_scalars();
        for (col, entity) in self.scalars.iter_mut().zip(&self.series) {
            let values = std::mem::replace(col, Vec::with_capacity(rows));
            let list = ListArray::new(
                Arc::new(Field::new_list_field(DataType::Float64, true)),
                offsets.clone(),
                Arc::new(Float64Array::from(values)),
                None,
            );
            chunks.send(entity, [(scalars.clone(), list)].into_iter().collect())?;
        }
        Ok(())
    }

    /// One chunk per moving body: its translations and rotations.
    fn send_transforms(
        &mut self,
        chunks: &mut Chunks,
        offsets: &OffsetBuffer<i32>,
        rows: usize,
    ) -> Result<(), RecordError> {
        let (translation, quaternion) = (
            Transform3D::descriptor_translation(),
            Transform3D::descriptor_quaternion(),
        );
        for k in 0..self.moving.len() {
            let t = std::mem::replace(&mut self.translations[k], Vec::with_capacity(3 * rows));
            let q = std::mem::replace(&mut self.rotations[k], Vec::with_capacity(4 * rows));
            let components = [
                (
                    translation.clone(),
                    fixed_list_column::<Translation3D>(t, offsets),
                ),
                (
                    quaternion.clone(),
                    fixed_list_column::<RotationQuat>(q, offsets),
                ),
            ];
            chunks.send(&self.moving[k], components.into_iter().collect())?;
        }
        Ok(())
    }

    /// One chunk per arrow: its origins and vectors.
    fn send_arrows(
        &mut self,
        chunks: &mut Chunks,
        offsets: &OffsetBuffer<i32>,
        rows: usize,
    ) -> Result<(), RecordError> {
        let (origins, vectors) = (
            Arrows3D::descriptor_origins(),
            Arrows3D::descriptor_vectors(),
        );
        for k in 0..self.arrows.len() {
            let o = std::mem::replace(&mut self.arrow_origins[k], Vec::with_capacity(3 * rows));
            let v = std::mem::replace(&mut self.arrow_vectors[k], Vec::with_capacity(3 * rows));
            let components = [
                (origins.clone(), fixed_list_column::<Position3D>(o, offsets)),
                (vectors.clone(), fixed_list_column::<Vector3D>(v, offsets)),
            ];
            chunks.send(&self.arrows[k], components.into_iter().collect())?;
        }
        Ok(())
    }

    /// The buffered rows' time columns (emptying the buffers): `sim_time` and `step`, or the
    /// layout's sequence timeline alone. They hold their data behind `Arc`s, so each
    /// entity's chunk shares them.
    fn time_columns(&mut self) -> Result<IntMap<TimelineName, TimeColumn>, RecordError> {
        let columns = match &self.sequence_timeline {
            Some(name) => {
                self.times.clear();
                let timeline = TimelineName::try_new(name).map_err(|e| self.rerun_error(e))?;
                vec![TimeColumn::new_sequence(timeline, self.steps.drain(..))]
            }
            None => vec![
                TimeColumn::new_duration_secs(SIM_TIME, self.times.drain(..)),
                TimeColumn::new_sequence(STEP, self.steps.drain(..)),
            ],
        };
        Ok(columns
            .into_iter()
            .map(|c| (*c.timeline().name(), c))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_ids_are_rerun_row_ids_counting_up_across_chunks() {
        let mut ids = RowIds::new(3, 2);
        let (a, b) = (ids.next_chunk(), ids.next_chunk());
        assert_eq!(a.data_type(), &<RowId as rerun::Loggable>::arrow_datatype());
        let all: Vec<RowId> = [a, b]
            .iter()
            .flat_map(|c| RowId::slice_from_arrow(c).to_vec())
            .collect();
        assert_eq!(all.len(), 6);
        for w in all.windows(2) {
            assert_eq!(w[1], w[0].next(), "{all:?}");
        }
    }
}
