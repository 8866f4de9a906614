//! The mission's journal: every decision as one JSON line, parsed back, and replayed.
//!
//! Owns [`Decision`], [`JournalEntry`], [`to_json_line`], [`parse_journal`], [`JournalError`],
//! [`JournalWriter`] (generic over [`Write`]) and [`super::Mission::replay`]. Does not own the
//! file: durability is the edge's. The app wraps an append-only `File` in a [`JournalWriter`] and
//! calls `File::sync_data` after each line (so a crash loses at most the line being written, and
//! [`parse_journal`] names a torn last line by its number).
//!
//! Replay: a mission is a pure function of its inputs, so a journal plus the recording it was
//! made on gives the whole mission again. [`super::Mission::replay`] takes the recording's inputs
//! in order (sensor messages and the times the edge ticked at) and applies each journaled
//! operator command (accepted or not) just before the first input stamped at or after the
//! command's time (ties: the command first, as the edge does when it applies commands before
//! ticking). Only [`Decision::Command`] entries are inputs; the others are what the replay must
//! give again, and comparing them tells whether it did.

use std::io::Write;

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use super::{Action, Event, Mission, MissionState, OperatorCommand, SensorMessage, ViewpointRef};
use crate::scaffold::Status;
use crate::types::Time;

/// One decision of the mission, or of its operator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "decision", rename_all = "snake_case")]
pub enum Decision {
    /// An operator command and the mission's answer.
    Command {
        id: String,
        action: Action,
        accepted: bool,
        reason: String,
    },
    StateChanged {
        from: MissionState,
        to: MissionState,
        reason: String,
    },
    /// A scaffold's status set (from None: the detector created it).
    ScaffoldStatus {
        scaffold: u32,
        from: Option<Status>,
        to: Status,
    },
    /// A plan: the viewpoints still to scan in tour order and the path to the first target.
    Plan {
        tour: Vec<ViewpointRef>,
        path_in_map: Vec<Point2<f64>>,
        tour_length_m: f64,
    },
}

/// A decision and the mission time it was taken at.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JournalEntry {
    pub time: Time,
    #[serde(flatten)]
    pub decision: Decision,
}

#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    #[error("journal line {line}: {source}")]
    Parse {
        line: usize,
        source: serde_json::Error,
    },
    #[error("journal: cannot encode an entry: {0}")]
    Encode(serde_json::Error),
    #[error("journal: cannot write: {0}")]
    Write(#[from] std::io::Error),
}

/// One entry as a JSON line (no newline inside, one at the end).
pub fn to_json_line(entry: &JournalEntry) -> Result<String, JournalError> {
    let mut line = serde_json::to_string(entry).map_err(JournalError::Encode)?;
    line.push('\n');
    Ok(line)
}

/// Every entry of a journal, in order; blank lines are skipped. Errors name the line (from 1).
pub fn parse_journal(text: &str) -> Result<Vec<JournalEntry>, JournalError> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|source| JournalError::Parse {
                line: i + 1,
                source,
            })
        })
        .collect()
}

/// Appends entries as JSON lines to any writer. The app wraps an append-only `File` and calls
/// `sync_data` after each [`JournalWriter::append`]; tests write to a `Vec<u8>`.
#[derive(Debug)]
pub struct JournalWriter<W: Write> {
    out: W,
    lines: usize,
}

impl<W: Write> JournalWriter<W> {
    pub fn new(out: W) -> Self {
        Self { out, lines: 0 }
    }

    /// Writes one entry as one line and flushes the writer.
    pub fn append(&mut self, entry: &JournalEntry) -> Result<(), JournalError> {
        self.out.write_all(to_json_line(entry)?.as_bytes())?;
        self.out.flush()?;
        self.lines += 1;
        Ok(())
    }

    /// Appends the entry of every [`Event::Decision`] among `events`.
    pub fn append_events(&mut self, events: &[Event]) -> Result<(), JournalError> {
        for e in events {
            if let Event::Decision(entry) = e {
                self.append(entry)?;
            }
        }
        Ok(())
    }

    /// Lines written so far.
    pub fn lines(&self) -> usize {
        self.lines
    }

    /// The writer, e.g. to `sync_data` the file it wraps.
    pub fn get_mut(&mut self) -> &mut W {
        &mut self.out
    }

    pub fn into_inner(self) -> W {
        self.out
    }
}

/// One input of a recorded mission, in the order the edge fed it.
#[derive(Debug, Clone, PartialEq)]
pub enum ReplayInput {
    Sensor(SensorMessage),
    Tick(Time),
}

impl ReplayInput {
    fn time(&self) -> Time {
        match self {
            ReplayInput::Sensor(m) => m.stamp(),
            ReplayInput::Tick(t) => *t,
        }
    }
}

impl Mission {
    /// Feeds `inputs` to this (fresh) mission and re-applies the journal's operator commands at
    /// their times (see the module doc); returns every event, in order. Commands later than the
    /// last input are applied at the end.
    pub fn replay(
        &mut self,
        inputs: impl IntoIterator<Item = ReplayInput>,
        journal: &[JournalEntry],
    ) -> Vec<Event> {
        let mut commands = journal
            .iter()
            .filter_map(|e| match &e.decision {
                Decision::Command { id, action, .. } => {
                    Some((e.time, OperatorCommand::new(id.clone(), action.clone())))
                }
                _ => None,
            })
            .peekable();
        let mut events = Vec::new();
        for input in inputs {
            while let Some((_, _)) = commands.peek().filter(|(t, _)| *t <= input.time()) {
                if let Some((t, cmd)) = commands.next() {
                    events.extend(self.command(cmd, t));
                }
            }
            match input {
                ReplayInput::Sensor(m) => events.extend(self.ingest(m)),
                ReplayInput::Tick(t) => events.extend(self.tick(t).events),
            }
        }
        for (t, cmd) in commands {
            events.extend(self.command(cmd, t));
        }
        events
    }
}
