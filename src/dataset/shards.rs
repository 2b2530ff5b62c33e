//! The shard writer: samples in, whole Parquet shards out (docs/dataset.md).
//!
//! Rows go out in the order they are pushed, in row groups of
//! `row_group_rows`, at most `rows_per_shard` to a shard, ZSTD-compressed.
//! A shard is written under `DIR/.tmp/` (outside the split folders, which
//! `datasets` and EasyR1 read whole), synced, and renamed to
//! `DIR/{split}/{prefix}-NNNNN.parquet` only when complete, so a split folder
//! never holds a partial shard. A writer that fails, or is dropped before
//! [`CorpusWriter::finish`], removes its temporary file; after a failure it
//! refuses further rows. The files carry no timestamps: the same samples and
//! options give the same bytes.
//!
//! One writer per corpus directory: creating one clears `DIR/.tmp/`.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use parquet::schema::types::ColumnPath;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::error::DatasetError;
use super::images::ImageOptions;
use super::layout::{HF_METADATA_KEY, Layout};
use super::manifest::MANIFEST_FILE;
use super::sample::{EncodedSample, Sample, Split};
use super::stats::CorpusStats;

/// Folder under the corpus root for shards being written.
pub const TEMP_DIR: &str = ".tmp";

/// Default rows per shard.
pub const DEFAULT_ROWS_PER_SHARD: usize = 1000;

/// Default rows per row group.
pub const DEFAULT_ROW_GROUP_ROWS: usize = 100;

/// Default first part of shard file names.
pub const DEFAULT_NAME_PREFIX: &str = "part";

/// ZSTD level of every column (3: zstd's default, fast with a good ratio).
const ZSTD_LEVEL: i32 = 3;

/// How the writer lays out and cuts the corpus.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WriterOptions {
    pub layout: Layout,
    pub images: ImageOptions,
    /// At most this many rows per shard (>= 1).
    pub rows_per_shard: usize,
    /// Rows per Parquet row group (>= 1).
    pub row_group_rows: usize,
    /// Shard files are `{name_prefix}-NNNNN.parquet`. Pieces of a
    /// partitioned run that will be merged need distinct prefixes
    /// (see [`partition_prefix`]).
    pub name_prefix: String,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            layout: Layout::default(),
            images: ImageOptions::default(),
            rows_per_shard: DEFAULT_ROWS_PER_SHARD,
            row_group_rows: DEFAULT_ROW_GROUP_ROWS,
            name_prefix: DEFAULT_NAME_PREFIX.to_string(),
        }
    }
}

/// The shard name prefix of piece `index` of a run split into `count`
/// pieces: `part` for a whole run, `part-pIII` otherwise, so merged pieces'
/// files never collide and sort in piece order.
pub fn partition_prefix(index: u32, count: u32) -> String {
    if count <= 1 {
        DEFAULT_NAME_PREFIX.to_string()
    } else {
        format!("{DEFAULT_NAME_PREFIX}-p{index:03}")
    }
}

/// The file name of shard `index`.
pub fn shard_file_name(prefix: &str, index: usize) -> String {
    format!("{prefix}-{index:05}.parquet")
}

/// One finished shard, as the manifest lists it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardInfo {
    pub split: Split,
    /// Path relative to the corpus root, `/`-separated: `train/part-00000.parquet`.
    pub file: String,
    pub rows: u64,
    /// SHA-256 of the file, lowercase hex.
    pub sha256: String,
    /// File size.
    pub bytes: u64,
}

/// What a finished writer produced: its shards, in the order written, and
/// the statistics of their rows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CorpusOutput {
    pub shards: Vec<ShardInfo>,
    pub stats: CorpusStats,
}

/// Where a shard's bytes go while it is written (a file; tests swap in
/// failing sinks).
pub(crate) trait ShardSink: Write + Send {
    /// Make the written bytes durable before the rename.
    fn sync(&mut self) -> io::Result<()>;
}

impl ShardSink for File {
    fn sync(&mut self) -> io::Result<()> {
        self.sync_all()
    }
}

type OpenSink = fn(&Path) -> io::Result<Box<dyn ShardSink>>;

fn open_file(path: &Path) -> io::Result<Box<dyn ShardSink>> {
    Ok(Box::new(File::create(path)?))
}

/// Hashes and counts what passes through to the sink.
struct HashingSink {
    sink: Box<dyn ShardSink>,
    hasher: Sha256,
    bytes: u64,
}

impl Write for HashingSink {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.sink.write(buf)?;
        self.hasher.update(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.sink.flush()
    }
}

/// The shard of a split being written.
struct ActiveShard {
    index: usize,
    tmp_path: PathBuf,
    writer: ArrowWriter<HashingSink>,
    rows: usize,
    stats: CorpusStats,
}

#[derive(Default)]
struct SplitState {
    next_index: usize,
    active: Option<ActiveShard>,
    pending: Vec<EncodedSample>,
}

/// Writes the shards of both splits of one corpus directory.
pub struct CorpusWriter {
    dir: PathBuf,
    options: WriterOptions,
    splits: BTreeMap<Split, SplitState>,
    output: CorpusOutput,
    poisoned: bool,
    open: OpenSink,
}

impl CorpusWriter {
    /// Start a new corpus in `dir` (created if missing). Refuses a
    /// directory that already holds a manifest or shards, so a run never
    /// mixes its shards with an older one's.
    pub fn create(dir: &Path, options: WriterOptions) -> Result<CorpusWriter, DatasetError> {
        check_options(&options)?;
        if dir.join(MANIFEST_FILE).exists() {
            return Err(DatasetError::Manifest {
                path: dir.join(MANIFEST_FILE),
                message: "the output directory already holds a corpus; choose an empty directory".into(),
            });
        }
        for split in Split::ALL {
            let folder = dir.join(split.as_str());
            let busy = std::fs::read_dir(&folder)
                .map(|mut d| d.next().is_some())
                .unwrap_or(false);
            if busy {
                return Err(DatasetError::Manifest {
                    path: folder,
                    message: "the split folder is not empty; choose an empty output directory".into(),
                });
            }
        }
        Self::open_dir(dir, options, CorpusOutput::default())
    }

    /// Go on writing a corpus whose first shards are finished: `done` lists
    /// them (numbered from 0 in each split, as this writer names them) with
    /// their statistics; new shards are numbered after them.
    pub fn resume(dir: &Path, options: WriterOptions, done: CorpusOutput) -> Result<CorpusWriter, DatasetError> {
        check_options(&options)?;
        Self::open_dir(dir, options, done)
    }

    fn open_dir(dir: &Path, options: WriterOptions, done: CorpusOutput) -> Result<CorpusWriter, DatasetError> {
        std::fs::create_dir_all(dir).map_err(|e| DatasetError::io(dir, "creating the corpus directory", e))?;
        let tmp = dir.join(TEMP_DIR);
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| DatasetError::io(&tmp, "clearing stale temporary shards", e))?;
        }
        let mut splits: BTreeMap<Split, SplitState> =
            Split::ALL.into_iter().map(|s| (s, SplitState::default())).collect();
        for shard in &done.shards {
            if let Some(state) = splits.get_mut(&shard.split) {
                state.next_index += 1;
            }
        }
        Ok(CorpusWriter {
            dir: dir.to_path_buf(),
            options,
            splits,
            output: done,
            poisoned: false,
            open: open_file,
        })
    }

    /// The options this writer was made with.
    pub fn options(&self) -> &WriterOptions {
        &self.options
    }

    /// Check and encode a sample, then queue it (see [`Self::push_encoded`]).
    pub fn push(&mut self, sample: Sample) -> Result<(), DatasetError> {
        let encoded = sample.encode(&self.options.images)?;
        self.push_encoded(encoded)
    }

    /// Queue an encoded sample for its split; a full row group is written,
    /// a full shard finished and renamed into place. On error the shard in
    /// progress is discarded and the writer stops.
    pub fn push_encoded(&mut self, sample: EncodedSample) -> Result<(), DatasetError> {
        if self.poisoned {
            return Err(DatasetError::Poisoned);
        }
        let split = sample.split;
        let state = self.splits.get_mut(&split).expect("every split has a state");
        state.pending.push(sample);
        let room = self.options.rows_per_shard - state.active.as_ref().map_or(0, |a| a.rows);
        if state.pending.len() >= self.options.row_group_rows.min(room) {
            let result = self.write_pending(split);
            self.check(result)?;
        }
        Ok(())
    }

    /// Shards finished so far, in the order written (a collector can
    /// checkpoint on them).
    pub fn shards(&self) -> &[ShardInfo] {
        &self.output.shards
    }

    /// Statistics of the rows in [`Self::shards`].
    pub fn stats(&self) -> &CorpusStats {
        &self.output.stats
    }

    /// Write what is queued for `split` and finish its open shard, so every
    /// row pushed to it so far is in finished shards (a collector that is
    /// done with a split checkpoints here; later pushes start a new shard).
    pub fn close_split(&mut self, split: Split) -> Result<(), DatasetError> {
        if self.poisoned {
            return Err(DatasetError::Poisoned);
        }
        let result = self.finish_split(split);
        self.check(result)
    }

    /// Write what is queued, finish the last shard of each split, and
    /// return every shard (train's first, then val's, each in order).
    pub fn finish(mut self) -> Result<CorpusOutput, DatasetError> {
        if self.poisoned {
            return Err(DatasetError::Poisoned);
        }
        for split in Split::ALL {
            let result = self.finish_split(split);
            self.check(result)?;
        }
        // Empty after a clean run; a failure to remove it is harmless.
        let _ = std::fs::remove_dir(self.dir.join(TEMP_DIR));
        let mut output = std::mem::take(&mut self.output);
        output.shards.sort_by_key(|s| s.split);
        Ok(output)
    }

    fn finish_split(&mut self, split: Split) -> Result<(), DatasetError> {
        while !self.splits[&split].pending.is_empty() {
            self.write_pending(split)?;
        }
        if self.splits[&split].active.is_some() {
            self.close_shard(split)?;
        }
        Ok(())
    }

    /// Poison the writer and drop its temporary shards when `result` failed.
    fn check(&mut self, result: Result<(), DatasetError>) -> Result<(), DatasetError> {
        if result.is_err() {
            self.poisoned = true;
            self.discard_active();
        }
        result
    }

    /// Write up to one row group of the split's queue (fewer when the
    /// shard is nearly full), finishing the shard when it is full.
    fn write_pending(&mut self, split: Split) -> Result<(), DatasetError> {
        if self.splits[&split].active.is_none() {
            let active = self.open_shard(split)?;
            self.splits.get_mut(&split).expect("split state").active = Some(active);
        }
        let (rows_per_shard, row_group_rows, layout) = (
            self.options.rows_per_shard,
            self.options.row_group_rows,
            self.options.layout,
        );
        let state = self.splits.get_mut(&split).expect("split state");
        let active = state.active.as_mut().expect("opened above");
        let n = state
            .pending
            .len()
            .min(row_group_rows)
            .min(rows_per_shard - active.rows);
        let rows: Vec<EncodedSample> = state.pending.drain(..n).collect();
        let batch = layout.record_batch(&rows)?;
        active
            .writer
            .write(&batch)
            .map_err(|e| DatasetError::parquet(&active.tmp_path, e))?;
        // Cut the row group here, so groups never straddle two pushes' worth.
        active
            .writer
            .flush()
            .map_err(|e| DatasetError::parquet(&active.tmp_path, e))?;
        active.rows += n;
        for row in &rows {
            active.stats.record(split, &row.target, row.images.len());
        }
        if active.rows == rows_per_shard {
            self.close_shard(split)?;
        }
        Ok(())
    }

    fn open_shard(&mut self, split: Split) -> Result<ActiveShard, DatasetError> {
        let tmp_dir = self.dir.join(TEMP_DIR);
        std::fs::create_dir_all(&tmp_dir)
            .map_err(|e| DatasetError::io(&tmp_dir, "creating the temporary folder", e))?;
        let index = self.splits[&split].next_index;
        let name = shard_file_name(&self.options.name_prefix, index);
        let tmp_path = tmp_dir.join(format!("{split}-{name}.partial"));
        let sink = (self.open)(&tmp_path).map_err(|e| DatasetError::io(&tmp_path, "creating a shard", e))?;
        let sink = HashingSink {
            sink,
            hasher: Sha256::new(),
            bytes: 0,
        };
        let schema = self.options.layout.schema();
        let writer = ArrowWriter::try_new(sink, schema.clone(), Some(writer_properties(&self.options, &schema)))
            .map_err(|e| DatasetError::parquet(&tmp_path, e))?;
        Ok(ActiveShard {
            index,
            tmp_path,
            writer,
            rows: 0,
            stats: CorpusStats::default(),
        })
    }

    /// Finish the split's shard: footer, sync, rename into the split folder.
    fn close_shard(&mut self, split: Split) -> Result<(), DatasetError> {
        let mut active = self
            .splits
            .get_mut(&split)
            .and_then(|s| s.active.take())
            .expect("a shard is open");
        let name = shard_file_name(&self.options.name_prefix, active.index);
        let result = seal(&mut active, &self.dir, split, &name);
        let ActiveShard {
            tmp_path,
            writer,
            stats,
            ..
        } = active;
        drop(writer);
        match result {
            Ok(info) => {
                self.splits.get_mut(&split).expect("split state").next_index += 1;
                self.output.shards.push(info);
                self.output.stats.merge(&stats);
                Ok(())
            }
            Err(e) => {
                let _ = std::fs::remove_file(&tmp_path);
                Err(e)
            }
        }
    }

    fn discard_active(&mut self) {
        for state in self.splits.values_mut() {
            state.pending.clear();
            if let Some(active) = state.active.take() {
                let tmp = active.tmp_path.clone();
                drop(active);
                let _ = std::fs::remove_file(&tmp);
            }
        }
    }

    #[cfg(test)]
    fn with_sink(mut self, open: OpenSink) -> Self {
        self.open = open;
        self
    }
}

impl Drop for CorpusWriter {
    /// A writer dropped before `finish` (an error in the collector, a
    /// panic) leaves no temporary shard behind.
    fn drop(&mut self) {
        self.discard_active();
        let _ = std::fs::remove_dir(self.dir.join(TEMP_DIR));
    }
}

/// Write the footer, sync, and rename the shard to `DIR/{split}/{name}`.
fn seal(active: &mut ActiveShard, dir: &Path, split: Split, name: &str) -> Result<ShardInfo, DatasetError> {
    let tmp = active.tmp_path.clone();
    let meta = active.writer.finish().map_err(|e| DatasetError::parquet(&tmp, e))?;
    debug_assert_eq!(meta.file_metadata().num_rows() as usize, active.rows);
    let sink = active.writer.inner_mut();
    sink.flush().map_err(|e| DatasetError::io(&tmp, "writing a shard", e))?;
    sink.sink
        .sync()
        .map_err(|e| DatasetError::io(&tmp, "syncing a shard", e))?;
    let sha256 = hex(&std::mem::take(&mut sink.hasher).finalize());
    let bytes = sink.bytes;
    let folder = dir.join(split.as_str());
    std::fs::create_dir_all(&folder).map_err(|e| DatasetError::io(&folder, "creating the split folder", e))?;
    let path = folder.join(name);
    std::fs::rename(&tmp, &path).map_err(|e| DatasetError::io(&path, "moving a finished shard into place", e))?;
    Ok(ShardInfo {
        split,
        file: format!("{split}/{name}"),
        rows: active.rows as u64,
        sha256,
        bytes,
    })
}

fn check_options(options: &WriterOptions) -> Result<(), DatasetError> {
    let bad = |message: &str| DatasetError::sample("-", "writer options", message);
    if options.rows_per_shard == 0 {
        return Err(bad("rows_per_shard must be at least 1"));
    }
    if options.row_group_rows == 0 {
        return Err(bad("row_group_rows must be at least 1"));
    }
    let p = &options.name_prefix;
    if p.is_empty() || p.starts_with('.') || p.contains(['/', '\\']) {
        return Err(bad(
            "name_prefix must be a plain file name that does not start with `.`",
        ));
    }
    Ok(())
}

/// ZSTD everywhere, row groups cut at `row_group_rows`, no dictionary or
/// statistics on the image bytes (they are incompressible and unique), and
/// the Hugging Face features also in Parquet's own key-value metadata.
fn writer_properties(options: &WriterOptions, schema: &arrow::datatypes::Schema) -> WriterProperties {
    let image_bytes = ColumnPath::from(vec![
        "images".to_string(),
        "list".to_string(),
        "item".to_string(),
        "bytes".to_string(),
    ]);
    let features = schema.metadata().get(HF_METADATA_KEY).cloned().unwrap_or_default();
    WriterProperties::builder()
        .set_compression(Compression::ZSTD(
            ZstdLevel::try_new(ZSTD_LEVEL).expect("valid zstd level"),
        ))
        .set_max_row_group_row_count(Some(options.row_group_rows))
        .set_column_dictionary_enabled(image_bytes.clone(), false)
        .set_column_statistics_enabled(image_bytes, EnabledStatistics::None)
        .set_key_value_metadata(Some(vec![KeyValue::new(HF_METADATA_KEY.to_string(), features)]))
        .build()
}

/// Lowercase hex of a digest.
pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 and size of a file, read in chunks.
pub fn file_sha256(path: &Path) -> Result<(String, u64), DatasetError> {
    let mut file = File::open(path).map_err(|e| DatasetError::io(path, "opening", e))?;
    let mut hasher = Sha256::new();
    let bytes = io::copy(&mut file, &mut hasher).map_err(|e| DatasetError::io(path, "reading", e))?;
    Ok((hex(&hasher.finalize()), bytes))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::example::example_samples;

    /// A sink that accepts `limit` bytes, then fails like a full disk.
    struct FullDisk {
        left: usize,
        file: File,
    }

    impl Write for FullDisk {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if buf.len() > self.left {
                return Err(io::Error::new(io::ErrorKind::StorageFull, "no space left on device"));
            }
            self.left -= buf.len();
            self.file.write(buf)
        }
        fn flush(&mut self) -> io::Result<()> {
            self.file.flush()
        }
    }

    impl ShardSink for FullDisk {
        fn sync(&mut self) -> io::Result<()> {
            self.file.sync_all()
        }
    }

    fn full_disk(path: &Path) -> io::Result<Box<dyn ShardSink>> {
        Ok(Box::new(FullDisk {
            left: 3_000,
            file: File::create(path)?,
        }))
    }

    fn options() -> WriterOptions {
        WriterOptions {
            rows_per_shard: 4,
            row_group_rows: 2,
            ..WriterOptions::default()
        }
    }

    fn folder_entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .map(|d| {
                d.filter_map(|e| e.ok())
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        names.sort();
        names
    }

    #[test]
    fn dataset_shards_failing_sink_leaves_no_partial_shard() {
        let dir = tempfile::tempdir().unwrap();
        let mut writer = CorpusWriter::create(dir.path(), options())
            .unwrap()
            .with_sink(full_disk);
        let mut failed = None;
        for sample in example_samples() {
            if let Err(e) = writer.push(sample) {
                failed = Some(e);
                break;
            }
        }
        let err = failed.expect("the sink fills up");
        assert!(err.to_string().contains("no space left"), "{err}");
        assert!(folder_entries(&dir.path().join(TEMP_DIR)).is_empty());
        for split in Split::ALL {
            assert!(folder_entries(&dir.path().join(split.as_str())).is_empty());
        }
        let next = example_samples().remove(0);
        assert!(matches!(writer.push(next), Err(DatasetError::Poisoned)));
        assert!(matches!(writer.finish(), Err(DatasetError::Poisoned)));
    }

    #[test]
    fn dataset_shards_cut_at_rows_per_shard_and_hash_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let mut writer = CorpusWriter::create(dir.path(), options()).unwrap();
        let samples = example_samples();
        let train = samples.iter().filter(|s| s.split == Split::Train).count();
        for s in samples {
            writer.push(s).unwrap();
        }
        let out = writer.finish().unwrap();
        let train_shards: Vec<&ShardInfo> = out.shards.iter().filter(|s| s.split == Split::Train).collect();
        assert_eq!(train_shards.len(), train.div_ceil(4));
        assert!(train_shards.iter().all(|s| s.rows <= 4));
        assert_eq!(train_shards.iter().map(|s| s.rows).sum::<u64>(), train as u64);
        for shard in &out.shards {
            let (sha, bytes) = file_sha256(&dir.path().join(&shard.file)).unwrap();
            assert_eq!((sha, bytes), (shard.sha256.clone(), shard.bytes));
        }
        assert!(!dir.path().join(TEMP_DIR).exists());
        assert_eq!(out.stats.rows(Split::Train), train as u64);
        // A second writer refuses the same directory.
        assert!(CorpusWriter::create(dir.path(), options()).is_err());
    }

    #[test]
    fn dataset_shards_resume_numbers_after_done_shards() {
        let dir = tempfile::tempdir().unwrap();
        let mut samples = example_samples();
        samples.retain(|s| s.split == Split::Train);
        let rest = samples.split_off(4);
        let mut writer = CorpusWriter::create(dir.path(), options()).unwrap();
        for s in samples {
            writer.push(s).unwrap();
        }
        let done = writer.finish().unwrap();
        assert_eq!(done.shards.len(), 1);
        let mut writer = CorpusWriter::resume(dir.path(), options(), done).unwrap();
        for s in rest {
            writer.push(s).unwrap();
        }
        let out = writer.finish().unwrap();
        assert_eq!(out.shards[0].file, "train/part-00000.parquet");
        assert_eq!(out.shards[1].file, "train/part-00001.parquet");
    }

    #[test]
    fn dataset_shards_partition_prefixes_differ() {
        assert_eq!(partition_prefix(0, 1), "part");
        assert_eq!(partition_prefix(3, 8), "part-p003");
        assert_eq!(shard_file_name("part-p003", 12), "part-p003-00012.parquet");
    }
}
