//! Water queries on the GPU (`shaders/fluid/query.wgsl`; plain data and CPU twins in
//! [`crate::queries`]): answered at the end of every frame, copied into a read-back ring and
//! returned a frame late without blocking.

use super::passes::{shader, source};
use super::{Frame, GpuFluid};
use crate::error::{CascataError, Result};
use crate::fluid::buffers::{FluidBuffers, SimParamsGpu};
use crate::gpu::{ComputeKernel, Gpu, GpuArray, ReadbackRing, Slot, Upload};
use crate::queries::{MAX_QUERIES, WaterAnswer, WaterQuery};
use bytemuck::{Pod, Zeroable};
use std::sync::Arc;

/// `QueryFrame` of the fluid prelude (uniform).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, Default)]
pub struct QueryFrame {
    pub count: u32,
    pub spacing: f32,
    pub _q0: u32,
    pub _q1: u32,
}

/// `q.w` of a column query in `query.wgsl` (a point query is 0).
pub const QUERY_COLUMN: f32 = 1.0;

/// Answers to the queries of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Answers {
    /// The serial of the frame they describe (one more each step call, wrapping).
    pub frame: u32,
    /// The queries, as set then.
    pub queries: Arc<[WaterQuery]>,
    /// One answer per query.
    pub answers: Vec<WaterAnswer>,
}

pub(crate) struct Queries {
    list: Arc<[WaterQuery]>,
    kernel: ComputeKernel,
    frame: GpuArray<QueryFrame>,
    points: GpuArray<[f32; 4]>,
    answers: GpuArray<[f32; 4]>,
    groups: [wgpu::BindGroup; 2],
    pub(super) ring: ReadbackRing<(u32, Arc<[WaterQuery]>)>,
    latest: Option<Answers>,
}

impl Queries {
    pub(crate) fn new(gpu: &Gpu, b: &FluidBuffers) -> Self {
        let r4 = Slot::read::<[f32; 4]>();
        let kernel = ComputeKernel::new(
            gpu,
            &shader(gpu, "query", source("query")),
            "query",
            &[
                Slot::uniform::<SimParamsGpu>(),
                Slot::uniform::<QueryFrame>(),
                Slot::read::<u32>(),
                r4,
                r4,
                Slot::read::<f32>(),
                r4,
                Slot::read_write::<[f32; 4]>(),
            ],
        );
        let none = wgpu::BufferUsages::empty();
        let frame = GpuArray::new(gpu, "query frame", 1, wgpu::BufferUsages::UNIFORM);
        let points = GpuArray::new(gpu, "queries", MAX_QUERIES as u64, none);
        let answers = GpuArray::new(gpu, "answers", MAX_QUERIES as u64, none);
        let groups = [0, 1].map(|c| {
            kernel.bind(
                gpu,
                &[
                    b.params.raw(),
                    frame.raw(),
                    b.cells.raw(),
                    b.pos[c].raw(),
                    b.vel[c].raw(),
                    b.density.raw(),
                    points.raw(),
                    answers.raw(),
                ],
            )
        });
        Self {
            list: Arc::from([]),
            kernel,
            frame,
            points,
            answers,
            groups,
            ring: ReadbackRing::new("cascata answer ring", MAX_QUERIES as u64 * 16, 3),
            latest: None,
        }
    }
}

impl GpuFluid {
    /// Sets the queries every following frame answers (at most [`MAX_QUERIES`]; none to stop).
    pub fn set_queries(&mut self, queries: &[WaterQuery]) -> Result<()> {
        let gpu = self.gpu.clone();
        self.write_queries(queries, &mut &gpu)
    }

    /// [`GpuFluid::set_queries`] from this frame on, written with the frame (the coupling's
    /// per-frame probes).
    pub(crate) fn set_frame_queries(
        &mut self,
        frame: &mut Frame,
        queries: &[WaterQuery],
    ) -> Result<()> {
        self.write_queries(queries, frame.recorder())
    }

    fn write_queries(&mut self, queries: &[WaterQuery], up: &mut impl Upload) -> Result<()> {
        if queries.len() > MAX_QUERIES {
            return Err(CascataError::TooMany {
                what: "queries",
                max: MAX_QUERIES as u32,
            });
        }
        for q in queries {
            let v = match *q {
                WaterQuery::Column { x, z } => [x, 0.0, z],
                WaterQuery::Point(p) => p.to_array(),
            };
            if let Some(&c) = v.iter().find(|c| !c.is_finite()) {
                return Err(CascataError::NotFinite {
                    field: "query",
                    value: c,
                });
            }
        }
        let q = &mut self.queries;
        if *q.list != *queries {
            q.list = Arc::from(queries);
        }
        let data: Vec<[f32; 4]> = queries
            .iter()
            .map(|q| match *q {
                WaterQuery::Column { x, z } => [x, 0.0, z, QUERY_COLUMN],
                WaterQuery::Point(p) => p.extend(0.0).into(),
            })
            .collect();
        q.points.upload(up, 0, &data);
        q.frame.upload(
            up,
            0,
            &[QueryFrame {
                count: data.len() as u32,
                spacing: self.params.spacing,
                ..Default::default()
            }],
        );
        Ok(())
    }

    /// Stage: answers the queries on the frame's particles (the last grid's cells) and copies
    /// the answers into the read-back ring (skipped, and said in the log, when every slot is
    /// still in flight).
    pub fn answer_queries(&mut self, frame: &mut Frame) {
        let q = &mut self.queries;
        if q.list.is_empty() {
            return;
        }
        let (g, n) = (&q.groups[self.cur], q.list.len() as u32);
        frame.recorder().stage("query", |p| {
            q.kernel.dispatch(p, g, n * crate::gpu::WORKGROUP)
        });
        let meta = (self.serial, Arc::clone(&q.list));
        let enc = frame.recorder().tail();
        if !q
            .ring
            .record_prefix(&self.gpu, enc, q.answers.raw(), n as u64 * 16, meta)
        {
            log::debug!("cascata: query answers of frame {} skipped", self.serial);
        }
    }

    /// The newest answers that have come back (about a frame old), without waiting.
    pub fn answers(&mut self) -> Result<Option<&Answers>> {
        self.gpu.poll()?;
        let q = &mut self.queries;
        if let Some(((frame, queries), bytes)) = q.ring.newest() {
            let raw: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&bytes);
            let answers = queries
                .iter()
                .zip(&raw)
                .map(|(q, a)| WaterAnswer::decode(q, *a))
                .collect();
            q.latest = Some(Answers {
                frame,
                queries,
                answers,
            });
        }
        Ok(q.latest.as_ref())
    }

    /// The answers of the last frame stepped, waiting for the GPU (tests, tools).
    pub fn answers_sync(&mut self) -> Result<Option<&Answers>> {
        self.gpu.wait()?;
        self.queries.ring.settle(&self.gpu)?;
        self.answers()
    }
}
