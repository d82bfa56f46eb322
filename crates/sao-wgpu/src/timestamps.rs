//! GPU timestamps per pass, where the device has `Features::TIMESTAMP_QUERY`: each pass a
//! frame records (the five of DESIGN §3, and half resolution's half depth and upsample and
//! temporal accumulation where the settings ask for them) writes a timestamp at its start
//! and end, in consecutive query slots in the order they run; [`crate::SaoPass::read_timings`]
//! turns them into [`sao::PassTimings`], the type the CPU path reports, so `sao bench` can
//! print both alike (the half depth counts toward `upsample`, as on the CPU).
//!
//! On Mesa's lavapipe (a CPU "GPU") the timestamps are written when the commands are queued,
//! not when llvmpipe has run the compute work, so the per-pass split and even the total are
//! far too small there: quote the wall-clock time ([`crate::GpuFrame::submit_to_done`]) on
//! lavapipe, and the timestamps on real GPUs.

use std::sync::mpsc;
use std::time::Duration;

use sao::PassTimings;

use crate::error::{Error, Result};

/// A pass that can be timed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum TimedPass {
    Csz,
    HalfDepth,
    Pyramid,
    Obscurance,
    BlurH,
    BlurV,
    Upsample,
    Temporal,
}

/// At most this many passes a frame.
const PASSES: u32 = 8;
const QUERIES: u32 = 2 * PASSES;
const BYTES: u64 = QUERIES as u64 * 8;

/// Query set and buffers for one frame's timestamps.
#[derive(Debug)]
pub(crate) struct Timestamps {
    query_set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// The passes of the frame being recorded, in slot order.
    order: Vec<TimedPass>,
    /// The passes whose timestamps the last resolved frame copied into `readback` (empty
    /// before the first).
    written: Vec<TimedPass>,
}

impl Timestamps {
    /// `None` when the device lacks `TIMESTAMP_QUERY`.
    pub(crate) fn new(device: &wgpu::Device) -> Option<Timestamps> {
        if !device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
            return None;
        }
        let query_set = device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("sao.timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: QUERIES,
        });
        let resolve = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sao.timestamps.resolve"),
            size: BYTES,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sao.timestamps.readback"),
            size: BYTES,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Some(Timestamps {
            query_set,
            resolve,
            readback,
            order: Vec::with_capacity(PASSES as usize),
            written: Vec::with_capacity(PASSES as usize),
        })
    }

    /// Starts a frame that records `passes`, in this order (at most [`PASSES`]).
    pub(crate) fn begin(&mut self, passes: &[TimedPass]) {
        assert!(passes.len() <= PASSES as usize, "more passes than query slots");
        self.order.clear();
        self.order.extend_from_slice(passes);
    }

    fn slot(&self, pass: TimedPass) -> u32 {
        let index = self.order.iter().position(|&p| p == pass);
        index.expect("a pass recorded that begin() did not list") as u32
    }

    /// Timestamp writes for a compute pass of this frame.
    pub(crate) fn compute(&self, pass: TimedPass) -> wgpu::ComputePassTimestampWrites<'_> {
        let index = self.slot(pass);
        wgpu::ComputePassTimestampWrites {
            query_set: &self.query_set,
            beginning_of_pass_write_index: Some(2 * index),
            end_of_pass_write_index: Some(2 * index + 1),
        }
    }

    /// Timestamp writes for a render pass of this frame.
    pub(crate) fn render(&self, pass: TimedPass) -> wgpu::RenderPassTimestampWrites<'_> {
        let index = self.slot(pass);
        wgpu::RenderPassTimestampWrites {
            query_set: &self.query_set,
            beginning_of_pass_write_index: Some(2 * index),
            end_of_pass_write_index: Some(2 * index + 1),
        }
    }

    /// Records the resolve of the slots this frame wrote and the copy into the mappable
    /// buffer, after the passes (unwritten slots are never resolved).
    pub(crate) fn resolve(&mut self, encoder: &mut wgpu::CommandEncoder) {
        let queries = 2 * self.order.len() as u32;
        encoder.resolve_query_set(&self.query_set, 0..queries, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, queries as u64 * 8);
        self.written.clone_from(&self.order);
    }

    /// Waits for the last frame that was submitted and returns its per-pass times.
    pub(crate) fn read(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Option<PassTimings>> {
        if self.written.is_empty() {
            return Ok(None);
        }
        let (send, receive) = mpsc::channel();
        self.readback.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = send.send(r);
        });
        device.poll(wgpu::PollType::wait_indefinitely())?;
        receive
            .recv()
            .map_err(|_| Error::DeviceLost("timestamp readback never completed".into()))??;
        let ticks: Vec<u64> = {
            let view = self
                .readback
                .get_mapped_range(..)
                .map_err(|e| Error::Validation(e.to_string()))?;
            bytemuck::pod_collect_to_vec(&view)
        };
        self.readback.unmap();
        let period = queue.get_timestamp_period() as f64;
        let mut t = PassTimings::default();
        for (i, pass) in self.written.iter().enumerate() {
            let ns = ticks[2 * i + 1].saturating_sub(ticks[2 * i]) as f64 * period;
            let d = Duration::from_nanos(ns.round() as u64);
            match pass {
                TimedPass::Csz => t.csz += d,
                TimedPass::Pyramid => t.pyramid += d,
                TimedPass::Obscurance => t.obscurance += d,
                TimedPass::BlurH => t.blur_h += d,
                TimedPass::BlurV => t.blur_v += d,
                TimedPass::HalfDepth | TimedPass::Upsample => t.upsample += d,
                TimedPass::Temporal => t.temporal += d,
            }
        }
        Ok(Some(t))
    }
}
