//! The 3D view on wgpu: instanced spheres for markers, cylinders for bones
//! and a ground grid (`shaders/scene.wgsl`), drawn inside egui's render
//! pass through a paint callback. Scene data is f32; the core's f64 is
//! converted once per frame in [`Scene`].

use std::num::NonZeroU64;

use eframe::egui_wgpu::{self, wgpu};
use wgpu::util::DeviceExt as _;

/// The WGSL of the view, embedded so the desktop and the web run the same.
pub const SCENE_WGSL: &str = include_str!("../../shaders/scene.wgsl");

/// The depth format eframe is asked for (24 bits, no stencil).
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24Plus;

/// One frame's worth of things to draw, in f32.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// Per sphere: centre xyz, radius, then colour rgba.
    pub spheres: Vec<[f32; 8]>,
    /// Per bone: end a xyz, radius, end b xyz, 0, then colour rgba.
    pub bones: Vec<[f32; 12]>,
    pub uniforms: Uniforms,
}

/// What the shaders read from their uniform buffer.
#[derive(Clone, Copy, Debug, Default)]
pub struct Uniforms {
    pub view_proj: [[f32; 4]; 4],
    pub eye: [f32; 4],
    pub up: [f32; 4],
    /// Half extent, spacing, ground height along `up`, 0.
    pub grid: [f32; 4],
    pub grid_centre: [f32; 4],
}

impl Uniforms {
    fn to_floats(self) -> [f32; 32] {
        let mut out = [0.0; 32];
        for (c, col) in self.view_proj.iter().enumerate() {
            out[c * 4..c * 4 + 4].copy_from_slice(col);
        }
        out[16..20].copy_from_slice(&self.eye);
        out[20..24].copy_from_slice(&self.up);
        out[24..28].copy_from_slice(&self.grid);
        out[28..32].copy_from_slice(&self.grid_centre);
        out
    }
}

/// GPU objects, kept in egui's callback resources.
#[derive(Debug)]
pub struct Renderer {
    sphere_pipeline: wgpu::RenderPipeline,
    bone_pipeline: wgpu::RenderPipeline,
    grid_pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    uniforms: wgpu::Buffer,
    sphere_mesh: Mesh,
    cylinder_mesh: Mesh,
    sphere_instances: Instances,
    bone_instances: Instances,
}

#[derive(Debug)]
struct Mesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    count: u32,
}

#[derive(Debug)]
struct Instances {
    buffer: wgpu::Buffer,
    capacity: u64,
    count: u32,
    label: &'static str,
}

impl Instances {
    fn new(device: &wgpu::Device, label: &'static str) -> Self {
        let capacity = 4096;
        Self {
            buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: capacity,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            capacity,
            count: 0,
            label,
        }
    }

    fn upload(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, data: &[f32], stride: usize) {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let size = bytes.len() as u64;
        if size > self.capacity {
            self.capacity = size.next_power_of_two();
            self.buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: self.capacity,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
        }
        if !bytes.is_empty() {
            queue.write_buffer(&self.buffer, 0, bytes);
        }
        self.count = u32::try_from(data.len() / stride).unwrap_or(u32::MAX);
    }
}

fn mesh(device: &wgpu::Device, label: &str, vertices: &[[f32; 6]], indices: &[u32]) -> Mesh {
    let flat: Vec<f32> = vertices.iter().flatten().copied().collect();
    Mesh {
        vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytemuck::cast_slice(&flat),
            usage: wgpu::BufferUsages::VERTEX,
        }),
        indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytemuck::cast_slice(indices),
            usage: wgpu::BufferUsages::INDEX,
        }),
        count: u32::try_from(indices.len()).unwrap_or(0),
    }
}

/// A UV sphere of radius 1: positions and normals (equal), and indices.
#[must_use]
pub fn sphere_geometry(rings: u32, segments: u32) -> (Vec<[f32; 6]>, Vec<u32>) {
    let mut v = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            let p = [
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            ];
            v.push([p[0], p[1], p[2], p[0], p[1], p[2]]);
        }
    }
    let mut i = Vec::new();
    let row = segments + 1;
    for r in 0..rings {
        for s in 0..segments {
            let a = r * row + s;
            let b = a + row;
            i.extend_from_slice(&[a, b, a + 1, a + 1, b, b + 1]);
        }
    }
    (v, i)
}

/// An open cylinder of radius 1 along y from 0 to 1.
#[must_use]
pub fn cylinder_geometry(segments: u32) -> (Vec<[f32; 6]>, Vec<u32>) {
    let mut v = Vec::new();
    for s in 0..=segments {
        let phi = std::f32::consts::TAU * s as f32 / segments as f32;
        let (x, z) = (phi.cos(), phi.sin());
        v.push([x, 0.0, z, x, 0.0, z]);
        v.push([x, 1.0, z, x, 0.0, z]);
    }
    let mut i = Vec::new();
    for s in 0..segments {
        let a = 2 * s;
        i.extend_from_slice(&[a, a + 1, a + 2, a + 2, a + 1, a + 3]);
    }
    (v, i)
}

fn vertex_attributes() -> [wgpu::VertexAttribute; 2] {
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3]
}

impl Renderer {
    /// Builds the pipelines for the render state eframe made.
    #[must_use]
    pub fn new(state: &egui_wgpu::RenderState) -> Self {
        let device = &state.device;
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("mokey scene"),
            source: wgpu::ShaderSource::Wgsl(SCENE_WGSL.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("mokey uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: NonZeroU64::new(128),
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("mokey scene"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mokey uniforms"),
            contents: bytemuck::cast_slice(&Uniforms::default().to_floats()),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mokey uniforms"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            }],
        });
        let depth = |write: bool| wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(write),
            depth_compare: Some(wgpu::CompareFunction::LessEqual),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        };
        let target = wgpu::ColorTargetState {
            format: state.target_format,
            blend: Some(wgpu::BlendState::ALPHA_BLENDING),
            write_mask: wgpu::ColorWrites::ALL,
        };
        let mesh_attrs = vertex_attributes();
        let mesh_layout = wgpu::VertexBufferLayout {
            array_stride: 24,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &mesh_attrs,
        };
        let sphere_attrs = wgpu::vertex_attr_array![2 => Float32x4, 3 => Float32x4];
        let bone_attrs = wgpu::vertex_attr_array![2 => Float32x4, 3 => Float32x4, 4 => Float32x4];
        let lit = |entry: &str, instance: wgpu::VertexBufferLayout<'_>, label: &str| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                    buffers: &[Some(mesh_layout.clone()), Some(instance)],
                },
                primitive: wgpu::PrimitiveState {
                    cull_mode: None,
                    ..wgpu::PrimitiveState::default()
                },
                depth_stencil: Some(depth(true)),
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some("fs_lit"),
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                    targets: &[Some(target.clone())],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let sphere_pipeline = lit(
            "vs_sphere",
            wgpu::VertexBufferLayout {
                array_stride: 32,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &sphere_attrs,
            },
            "mokey spheres",
        );
        let bone_pipeline = lit(
            "vs_bone",
            wgpu::VertexBufferLayout {
                array_stride: 48,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &bone_attrs,
            },
            "mokey bones",
        );
        let grid_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("mokey grid"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_grid"),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(depth(false)),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_grid"),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                targets: &[Some(target)],
            }),
            multiview_mask: None,
            cache: None,
        });
        let (sv, si) = sphere_geometry(10, 16);
        let (cv, ci) = cylinder_geometry(12);
        Self {
            sphere_pipeline,
            bone_pipeline,
            grid_pipeline,
            bind_group,
            uniforms,
            sphere_mesh: mesh(device, "mokey sphere", &sv, &si),
            cylinder_mesh: mesh(device, "mokey cylinder", &cv, &ci),
            sphere_instances: Instances::new(device, "mokey sphere instances"),
            bone_instances: Instances::new(device, "mokey bone instances"),
        }
    }

    fn prepare(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, scene: &Scene) {
        queue.write_buffer(
            &self.uniforms,
            0,
            bytemuck::cast_slice(&scene.uniforms.to_floats()),
        );
        let spheres: Vec<f32> = scene.spheres.iter().flatten().copied().collect();
        self.sphere_instances.upload(device, queue, &spheres, 8);
        let bones: Vec<f32> = scene.bones.iter().flatten().copied().collect();
        self.bone_instances.upload(device, queue, &bones, 12);
    }

    fn paint(&self, pass: &mut wgpu::RenderPass<'static>) {
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.set_pipeline(&self.grid_pipeline);
        pass.draw(0..6, 0..1);
        for (pipeline, mesh, instances) in [
            (
                &self.bone_pipeline,
                &self.cylinder_mesh,
                &self.bone_instances,
            ),
            (
                &self.sphere_pipeline,
                &self.sphere_mesh,
                &self.sphere_instances,
            ),
        ] {
            if instances.count == 0 {
                continue;
            }
            pass.set_pipeline(pipeline);
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_vertex_buffer(1, instances.buffer.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..mesh.count, 0, 0..instances.count);
        }
    }
}

/// The paint callback: one scene, drawn by the [`Renderer`] in the
/// callback resources.
#[derive(Debug)]
pub struct SceneCallback(pub Scene);

impl egui_wgpu::CallbackTrait for SceneCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(renderer) = resources.get_mut::<Renderer>() {
            renderer.prepare(device, queue, &self.0);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: eframe::egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(renderer) = resources.get::<Renderer>() {
            renderer.paint(pass);
        }
    }
}
