//! An `.rrd` file written by a Rerun log sink of our own: messages are encoded in the thread that
//! sends them (Rerun's batcher thread), optionally without compression.
//!
//! Why not `rerun::sink::FileSink`: it always LZ4-compresses and hands every message to one more
//! thread; on a two-core machine that compression alone was most of what a recording added to a
//! run (BENCHMARKS.md, "Rerun recording overhead"). The format is the same: the stream header
//! says whether the messages are compressed, and every reader of rerun 0.36 (the viewer,
//! `rerun rrd verify`, re_log_encoding's decoder) reads both.
//!
//! The file is never left without its footer: [`RrdFile::close`] finishes it and reports
//! errors; if that is never called (a panic unwinding), dropping the last handle finishes it.

use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use anyhow::Context as _;
use rerun::external::re_build_info::CrateVersion;
use rerun::external::re_log_encoding::{Encoder, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};

/// How a recording's messages are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RrdCompression {
    /// Uncompressed: about twice the size, and the cheapest to write.
    Off,
    /// LZ4, as Rerun's own file sink writes.
    Lz4,
}

impl RrdCompression {
    fn options(self) -> EncodingOptions {
        match self {
            Self::Off => EncodingOptions::PROTOBUF_UNCOMPRESSED,
            Self::Lz4 => EncodingOptions::PROTOBUF_COMPRESSED,
        }
    }
}

struct State {
    /// `None` once closed.
    encoder: Option<Encoder<BufWriter<File>>>,
    /// The first write error; later messages are dropped and `close` reports it.
    error: Option<String>,
}

/// A recording file being written; cheap to clone (all clones share the file).
#[derive(Clone)]
pub struct RrdFile {
    path: PathBuf,
    state: Arc<Mutex<State>>,
}

impl RrdFile {
    /// Creates (truncates) `path` and writes the stream header.
    pub fn create(path: &Path, compression: RrdCompression) -> anyhow::Result<Self> {
        let file = File::create(path).with_context(|| format!("cannot create the recording {}", path.display()))?;
        let encoder = Encoder::new_eager(CrateVersion::LOCAL, compression.options(), BufWriter::new(file))
            .with_context(|| format!("cannot write the recording {}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            state: Arc::new(Mutex::new(State {
                encoder: Some(encoder),
                error: None,
            })),
        })
    }

    /// The sink to give the recording stream.
    pub fn sink(&self) -> Box<dyn LogSink> {
        Box::new(Sink(self.clone()))
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic while holding the lock leaves the encoder as consistent as an I/O error
        // would; keep going so that the file still gets its footer.
        self.state.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Writes the footer and the end-of-stream marker and flushes the file. Call after the
    /// recording stream's last `flush_blocking`; messages sent afterwards are dropped.
    pub fn close(&self) -> anyhow::Result<()> {
        let mut state = self.lock();
        let encoder = state.encoder.take();
        if let Some(e) = state.error.take() {
            anyhow::bail!("cannot write the recording {}: {e}", self.path.display());
        }
        let Some(mut encoder) = encoder else {
            return Ok(());
        };
        let context = || format!("cannot finish the recording {}", self.path.display());
        encoder.finish().with_context(context)?;
        let mut file = encoder.into_inner().with_context(context)?;
        file.flush().with_context(context)?;
        Ok(())
    }
}

struct Sink(RrdFile);

impl LogSink for Sink {
    fn send(&self, msg: LogMsg) {
        let mut state = self.0.lock();
        let State { encoder, error } = &mut *state;
        if error.is_some() {
            return;
        }
        if let Some(encoder) = encoder.as_mut()
            && let Err(e) = encoder.append(&msg)
        {
            *error = Some(e.to_string());
        }
    }

    fn flush_blocking(&self, _timeout: Duration) -> Result<(), SinkFlushError> {
        let mut state = self.0.lock();
        match state.encoder.as_mut().map(Encoder::flush_blocking) {
            Some(Err(e)) => Err(SinkFlushError::failed(e.to_string())),
            _ => Ok(()),
        }
    }

    fn defers_finalization_to_shutdown(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("forcelab-rrd-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn record(path: &Path, compression: RrdCompression) {
        let file = RrdFile::create(path, compression).unwrap();
        let rec = rerun::RecordingStreamBuilder::new("forcelab-test")
            .set_sinks(vec![file.sink()])
            .unwrap();
        rec.send_columns(
            "plots/x",
            [rerun::TimeColumn::new_duration_secs(
                "sim_time",
                (0..1000).map(f64::from),
            )],
            rerun::Scalars::update_fields()
                .with_scalars((0..1000).map(|i| f64::from(i).sin()))
                .columns_of_unit_batches()
                .unwrap(),
        )
        .unwrap();
        rec.flush_blocking().unwrap();
        file.close().unwrap();
    }

    /// Reads every message back with rerun's decoder; the stream must end cleanly.
    fn scalar_rows(path: &Path) -> usize {
        let bytes = std::fs::read(path).unwrap();
        let decoder = re_log_encoding::Decoder::<LogMsg>::decode_eager(bytes.as_slice()).unwrap();
        let mut rows = 0;
        for msg in decoder {
            if let LogMsg::ArrowMsg(_, arrow) = msg.unwrap() {
                let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).unwrap();
                if chunk.entity_path().to_string() == "/plots/x" {
                    rows += chunk.num_rows();
                }
            }
        }
        rows
    }

    #[test]
    fn both_compressions_read_back_whole_and_lz4_is_smaller() {
        let off = scratch("off.rrd");
        let lz4 = scratch("lz4.rrd");
        record(&off, RrdCompression::Off);
        record(&lz4, RrdCompression::Lz4);
        assert_eq!(scalar_rows(&off), 1000);
        assert_eq!(scalar_rows(&lz4), 1000);
        let size = |p: &Path| std::fs::metadata(p).unwrap().len();
        assert!(size(&lz4) < size(&off), "lz4 {} B vs off {} B", size(&lz4), size(&off));
    }

    #[test]
    fn an_unwritable_path_is_an_error_naming_it() {
        let path = Path::new("/nonexistent-dir/x.rrd");
        let e = RrdFile::create(path, RrdCompression::Off).err().expect("an error");
        assert!(format!("{e:#}").contains("/nonexistent-dir/x.rrd"), "{e:#}");
    }

    #[test]
    fn dropping_without_close_still_finishes_the_file() {
        let path = scratch("dropped.rrd");
        {
            let file = RrdFile::create(&path, RrdCompression::Off).unwrap();
            let rec = rerun::RecordingStreamBuilder::new("forcelab-test")
                .set_sinks(vec![file.sink()])
                .unwrap();
            rec.log("plots/x", &rerun::Scalars::single(1.0)).unwrap();
            // No flush, no close: the stream's drop flushes, the last handle's drop finishes.
        }
        assert_eq!(scalar_rows(&path), 1);
    }
}
