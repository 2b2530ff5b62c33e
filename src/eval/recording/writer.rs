//! An MCAP file being written: channels and their schemas added on first
//! use, zstd-compressed chunks, one sequence number per channel.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use anyhow::{Context, Result};
use mcap::records::MessageHeader;
use serde_json::Value;

use super::schemas::spec_of;

pub struct McapFile {
    writer: mcap::Writer<BufWriter<File>>,
    schemas: HashMap<&'static str, u16>,
    /// Channel id and the next sequence number, by topic.
    channels: HashMap<String, (u16, u32)>,
}

impl McapFile {
    pub fn create(path: &Path) -> Result<McapFile> {
        let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
        let writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .profile("")
            .library(concat!("pigeon ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .with_context(|| format!("starting {}", path.display()))?;
        Ok(McapFile {
            writer,
            schemas: HashMap::new(),
            channels: HashMap::new(),
        })
    }

    /// Write `message` (JSON) on `topic` at `log_ns`.
    pub fn write(&mut self, topic: &str, log_ns: u64, message: &Value) -> Result<()> {
        let (channel_id, sequence) = match self.channels.get_mut(topic) {
            Some((id, seq)) => {
                *seq += 1;
                (*id, *seq)
            }
            None => {
                let spec = spec_of(topic).with_context(|| format!("no schema for topic {topic}"))?;
                let schema_id = match self.schemas.get(spec.schema_name) {
                    Some(&id) => id,
                    None => {
                        let id = self
                            .writer
                            .add_schema(spec.schema_name, "jsonschema", spec.schema.as_bytes())?;
                        self.schemas.insert(spec.schema_name, id);
                        id
                    }
                };
                let id = self.writer.add_channel(schema_id, topic, "json", &BTreeMap::new())?;
                self.channels.insert(topic.to_string(), (id, 0));
                (id, 0)
            }
        };
        let data = serde_json::to_vec(message)?;
        self.writer.write_to_known_channel(
            &MessageHeader {
                channel_id,
                sequence,
                log_time: log_ns,
                publish_time: log_ns,
            },
            &data,
        )?;
        Ok(())
    }

    /// Write the summary and close the file.
    pub fn finish(mut self) -> Result<()> {
        self.writer.finish().context("finishing the MCAP file")?;
        Ok(())
    }
}
