//! GPU timestamps per pass, where the device has `Features::TIMESTAMP_QUERY`: each of the
//! five passes writes a timestamp at its start and end; [`crate::SaoPass::read_timings`]
//! turns them into [`sao::PassTimings`], the type the CPU path reports, so `sao bench` can
//! print both alike.
//!
//! On Mesa's lavapipe (a CPU "GPU") the timestamps are written when the commands are queued,
//! not when llvmpipe has run the compute work, so the per-pass split and even the total are
//! far too small there: quote the wall-clock time ([`crate::GpuFrame::submit_to_done`]) on
//! lavapipe, and the timestamps on real GPUs.

use std::sync::mpsc;
use std::time::Duration;

use sao::PassTimings;

use crate::error::{Error, Result};

/// Passes timed: csz, pyramid, obscurance, blur_h, blur_v.
pub(crate) const PASSES: u32 = 5;
const QUERIES: u32 = 2 * PASSES;
const BYTES: u64 = QUERIES as u64 * 8;

/// Query set and buffers for one frame's timestamps.
#[derive(Debug)]
pub(crate) struct Timestamps {
    query_set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// True once a frame has copied its timestamps into `readback`.
    written: bool,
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
            written: false,
        })
    }

    /// Timestamp writes for compute pass `index` (0..PASSES).
    pub(crate) fn compute(&self, index: u32) -> wgpu::ComputePassTimestampWrites<'_> {
        wgpu::ComputePassTimestampWrites {
            query_set: &self.query_set,
            beginning_of_pass_write_index: Some(2 * index),
            end_of_pass_write_index: Some(2 * index + 1),
        }
    }

    /// Timestamp writes for render pass `index` (0..PASSES).
    pub(crate) fn render(&self, index: u32) -> wgpu::RenderPassTimestampWrites<'_> {
        wgpu::RenderPassTimestampWrites {
            query_set: &self.query_set,
            beginning_of_pass_write_index: Some(2 * index),
            end_of_pass_write_index: Some(2 * index + 1),
        }
    }

    /// Records the resolve and the copy into the mappable buffer, after the passes.
    pub(crate) fn resolve(&mut self, encoder: &mut wgpu::CommandEncoder) {
        encoder.resolve_query_set(&self.query_set, 0..QUERIES, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, BYTES);
        self.written = true;
    }

    /// Waits for the last frame that was submitted and returns its per-pass times.
    pub(crate) fn read(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Option<PassTimings>> {
        if !self.written {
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
        let pass = |i: usize| {
            let ns = ticks[2 * i + 1].saturating_sub(ticks[2 * i]) as f64 * period;
            Duration::from_nanos(ns.round() as u64)
        };
        Ok(Some(PassTimings {
            csz: pass(0),
            pyramid: pass(1),
            obscurance: pass(2),
            blur_h: pass(3),
            blur_v: pass(4),
        }))
    }
}
