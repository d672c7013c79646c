//! The overseer's side panel: time, city (levels, new city, save/load,
//! autosave), tools, overlays with legend, every model parameter with a
//! reset, statistics plots, the street network's figures and the inspector.

use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPrimaryContextPass, egui};
use egui_plot::{Legend, Line, Plot, PlotPoint, PlotPoints};

use crate::game::time::{MeasuredRate, SPEEDS, SimSpeed};
use crate::io::level::{GeneratedTerrain, Level, TerrainSource};
use crate::render::city::ViewSettings;
use crate::scene::geometry::Overlay;
use crate::sim::grid::{LandUse, PatchGrid};
use crate::sim::params::{ParamGroup, ParamSlot, SimParams};
use crate::sim::setup::{CityEpoch, CityLayout};
use crate::sim::stats::{StatsHistory, StatsRow};
use crate::sim::zoning::{PaintHistory, inspect};
use crate::ui::requests::{WorldRequest, WorldRequests};
use crate::ui::{LevelBaseline, ToolKind, UiState};

pub(super) fn plugin(app: &mut App) {
    app.add_systems(
        EguiPrimaryContextPass,
        draw_panel.in_set(crate::ui::OverseerUiSystems::Draw),
    );
}

fn draw_panel(
    mut contexts: EguiContexts,
    mut ui_state: ResMut<UiState>,
    mut speed: ResMut<SimSpeed>,
    rate: Res<MeasuredRate>,
    mut view: ResMut<ViewSettings>,
    mut params: Option<ResMut<SimParams>>,
    baseline: Res<LevelBaseline>,
    mut history: ResMut<PaintHistory>,
    mut requests: ResMut<WorldRequests>,
    mut grid: Option<ResMut<PatchGrid>>,
    layout: Option<Res<CityLayout>>,
    stats_history: Option<Res<StatsHistory>>,
    mut plot_cache: Local<PlotCache>,
    (city_epoch, clock): (Option<Res<CityEpoch>>, Option<Res<crate::sim::SimClock>>),
    graph: Option<Res<crate::sim::streets::StreetGraph>>,
) -> Result {
    let epoch = city_epoch.map_or(0, |e| e.0);
    let tick = clock.map_or(0, |c| c.tick);
    let ctx = contexts.ctx_mut()?;
    egui::Window::new("Overseer")
        .anchor(egui::Align2::RIGHT_TOP, [-8.0, 8.0])
        .default_width(340.0)
        .max_height(ctx.content_rect().height() - 24.0)
        .resizable(true)
        .collapsible(true)
        .show(ctx, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                if let Some((text, error)) = &ui_state.message {
                    let colour = if *error {
                        egui::Color32::from_rgb(230, 90, 80)
                    } else {
                        egui::Color32::from_rgb(120, 200, 120)
                    };
                    ui.colored_label(colour, text);
                }
                egui::CollapsingHeader::new("Time")
                    .default_open(true)
                    .show(ui, |ui| {
                        time_section(ui, &mut speed, &rate);
                    });
                egui::CollapsingHeader::new("City").show(ui, |ui| {
                    city_section(ui, &mut ui_state, &mut requests);
                });
                egui::CollapsingHeader::new("Tools")
                    .default_open(true)
                    .show(ui, |ui| {
                        tools_section(ui, &mut ui_state, &mut history, grid.as_deref_mut());
                    });
                egui::CollapsingHeader::new("Overlays").show(ui, |ui| {
                    overlay_section(ui, &mut view);
                });
                if let Some(params) = params.as_deref_mut() {
                    egui::CollapsingHeader::new("Parameters").show(ui, |ui| {
                        params_section(ui, params, &baseline.params, &mut ui_state);
                    });
                }
                if let Some(history) = &stats_history {
                    egui::CollapsingHeader::new("Statistics")
                        .default_open(true)
                        .show(ui, |ui| {
                            stats_section(
                                ui,
                                history,
                                grid.as_deref(),
                                &mut plot_cache,
                                (epoch, tick),
                            );
                        });
                }
                if let (Some(graph), Some(grid), Some(params)) =
                    (graph.as_deref(), grid.as_deref(), params.as_deref())
                {
                    egui::CollapsingHeader::new("Streets").show(ui, |ui| {
                        streets_section(ui, graph, grid, params, &mut ui_state, &mut view);
                    });
                }
                if let (Some(grid), Some(layout), Some(params)) =
                    (grid.as_deref(), layout.as_deref(), params.as_deref())
                {
                    egui::CollapsingHeader::new("Inspector")
                        .default_open(true)
                        .show(ui, |ui| {
                            inspector_section(ui, &ui_state, grid, params, layout, tick);
                        });
                }
                ui.separator();
                ui.small("F1: every shortcut");
            });
        });
    Ok(())
}

fn time_section(ui: &mut egui::Ui, speed: &mut SimSpeed, rate: &MeasuredRate) {
    ui.horizontal(|ui| {
        let label = if speed.paused { "Resume" } else { "Pause" };
        if ui.button(label).clicked() {
            speed.paused = !speed.paused;
        }
        if ui.button("Step 1 tick").clicked() {
            speed.paused = true;
            speed.step_once = true;
        }
    });
    ui.horizontal_wrapped(|ui| {
        for (n, tps) in SPEEDS.iter().enumerate() {
            let text = tps.map_or("max".to_string(), |t| format!("{t:.0}/s"));
            if ui.selectable_label(speed.speed == n, text).clicked() {
                speed.speed = n;
                speed.paused = false;
            }
        }
    });
    ui.label(format!(
        "{:.0} ticks per second measured",
        rate.ticks_per_second
    ));
}

fn city_section(ui: &mut egui::Ui, state: &mut UiState, requests: &mut WorldRequests) {
    ui.label("Open a level");
    let names: Vec<String> = state
        .levels
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let current = names
        .get(state.picked_level)
        .cloned()
        .unwrap_or_else(|| "(no levels found)".into());
    ui.horizontal(|ui| {
        egui::ComboBox::from_id_salt("level picker")
            .selected_text(current)
            .show_ui(ui, |ui| {
                for (n, name) in names.iter().enumerate() {
                    ui.selectable_value(&mut state.picked_level, n, name);
                }
            });
        if ui.button("Open").clicked()
            && let Some(path) = state.levels.get(state.picked_level).cloned()
        {
            match Level::load(&path) {
                Ok(level) => requests
                    .0
                    .push(WorldRequest::Found(Box::new(level), Some(path))),
                Err(e) => state.warn(e.to_string()),
            }
        }
        if ui.button("Rescan").clicked() {
            state.levels = crate::ui::list_levels();
        }
    });
    ui.separator();
    ui.label("New city on generated terrain");
    ui.add(egui::DragValue::new(&mut state.new_terrain_seed).prefix("terrain seed "));
    ui.add(egui::Slider::new(&mut state.new_size, 64..=2048).text("size (patches)"));
    ui.add(egui::Slider::new(&mut state.new_water_level, 0.0..=0.8).text("water level"));
    if ui.button("Found new city").clicked() {
        let level = Level {
            name: format!("Generated {}", state.new_terrain_seed),
            size: (state.new_size, state.new_size),
            seed: state.new_terrain_seed as u64,
            terrain: TerrainSource::Generated(GeneratedTerrain {
                seed: state.new_terrain_seed,
                water_level: state.new_water_level,
                ..Default::default()
            }),
            ..Default::default()
        };
        requests.0.push(WorldRequest::Found(Box::new(level), None));
    }
    ui.separator();
    ui.label("Save and load the world");
    ui.text_edit_singleline(&mut state.save_path);
    ui.horizontal(|ui| {
        if ui.button("Save").clicked() {
            requests
                .0
                .push(WorldRequest::Save(state.save_path.clone().into()));
        }
        if ui.button("Load").clicked() {
            requests
                .0
                .push(WorldRequest::Load(state.save_path.clone().into()));
        }
    });
    ui.separator();
    ui.label("Export (GeoJSON for GIS; glTF for Blender and game engines)");
    ui.text_edit_singleline(&mut state.export_path);
    ui.horizontal(|ui| {
        ui.add(
            egui::DragValue::new(&mut state.export_origin.0)
                .range(-180.0..=180.0)
                .speed(0.01)
                .prefix("lon "),
        );
        ui.add(
            egui::DragValue::new(&mut state.export_origin.1)
                .range(-85.0..=85.0)
                .speed(0.01)
                .prefix("lat "),
        );
    })
    .response
    .on_hover_text("where the map's south-west corner lies, degrees WGS84");
    ui.horizontal(|ui| {
        if ui.button("Export GeoJSON").clicked() {
            requests.0.push(WorldRequest::ExportGeoJson(
                state.export_path.clone().into(),
                state.export_origin,
            ));
        }
        if ui
            .button("Export glTF")
            .on_hover_text("a .glb beside it: terrain, water, roads, buildings in metres")
            .clicked()
        {
            let path = std::path::Path::new(&state.export_path).with_extension("glb");
            requests.0.push(WorldRequest::ExportGltf(path));
        }
    });
    ui.add(
        egui::Slider::new(&mut state.autosave_minutes, 0.0..=30.0)
            .text("autosave every (min, 0 off)"),
    );
    ui.add(egui::Slider::new(&mut state.autosave_keep, 1..=10).text("autosaves kept"));
}

fn tools_section(
    ui: &mut egui::Ui,
    state: &mut UiState,
    history: &mut PaintHistory,
    grid: Option<&mut PatchGrid>,
) {
    for tool in ToolKind::ALL {
        ui.radio_value(&mut state.tool, tool, tool.label());
    }
    if state.tool.is_brush() {
        ui.add(egui::Slider::new(&mut state.brush_radius, 0.5..=40.0).text("brush radius"));
    }
    match state.tool {
        ToolKind::GridRoads => {
            ui.add(egui::Slider::new(&mut state.grid_spacing, 2..=32).text("grid spacing"));
            ui.add(egui::Slider::new(&mut state.grid_deviation, 0.0..=8.0).text("grid deviation"));
        }
        ToolKind::OrganicRoads => {
            ui.add(egui::Slider::new(&mut state.organic_spacing, 2..=32).text("organic deviation"));
        }
        ToolKind::Honey => {
            ui.horizontal(|ui| {
                ui.radio_value(&mut state.honey_kind, LandUse::Residential, "residential");
                ui.radio_value(&mut state.honey_kind, LandUse::Commercial, "commercial");
            });
            ui.add(egui::Slider::new(&mut state.honey_strength, 1..=255).text("strength"));
        }
        ToolKind::DrawPrimary => {
            ui.checkbox(&mut state.primary_routed, "route it along the terrain")
                .on_hover_text("off: laid as the polyline through the points; on: a builder routes it from point to point, keeping the grade");
            ui.label(format!("{} points", state.primary_draft.len()));
            ui.horizontal(|ui| {
                let n = state.primary_draft.len();
                if ui
                    .add_enabled(n >= 2, egui::Button::new("Lay (Enter)"))
                    .clicked()
                {
                    state.primary_action = Some(crate::ui::DraftAction::Lay);
                }
                if ui
                    .add_enabled(n > 0, egui::Button::new("Back (Backspace)"))
                    .clicked()
                {
                    state.primary_action = Some(crate::ui::DraftAction::Back);
                }
                if ui.add_enabled(n > 0, egui::Button::new("Cancel")).clicked() {
                    state.primary_action = Some(crate::ui::DraftAction::Cancel);
                }
            });
            ui.small("Click points on the terrain. Ctrl+Z takes the road up again until the simulation runs on.");
        }
        ToolKind::RemovePrimary => {
            ui.small(
                "Click a primary road to remove its whole route (the streets that joined it stay).",
            );
        }
        _ => {}
    }
    if state.tool != ToolKind::Inspect {
        ui.small("Left button uses the tool; orbit with the right button. Esc: back to Inspect.");
    }
    ui.horizontal(|ui| {
        let (undo, redo) = (history.undo_len(), history.redo_len());
        if let Some(grid) = grid {
            if ui
                .add_enabled(undo > 0, egui::Button::new(format!("Undo ({undo})")))
                .clicked()
            {
                history.undo(grid);
            }
            if ui
                .add_enabled(redo > 0, egui::Button::new(format!("Redo ({redo})")))
                .clicked()
            {
                history.redo(grid);
            }
        }
    });
}

fn overlay_section(ui: &mut egui::Ui, view: &mut ViewSettings) {
    egui::ComboBox::from_id_salt("overlay")
        .selected_text(view.overlay.label())
        .show_ui(ui, |ui| {
            for o in Overlay::ALL {
                ui.selectable_value(&mut view.overlay, o, o.label());
            }
        });
    ui.checkbox(&mut view.show_buildings, "Show buildings and roads");
    for (rgb, meaning) in view.overlay.legend() {
        ui.horizontal(|ui| {
            let (rect, _) = ui.allocate_exact_size(egui::vec2(18.0, 12.0), egui::Sense::hover());
            ui.painter()
                .rect_filled(rect, 2.0, egui::Color32::from_rgb(rgb[0], rgb[1], rgb[2]));
            ui.label(meaning);
        });
    }
}

/// The street network as `metrics.json` measures it: counts live, the
/// costlier figures (circuity, blocks, density) on a button.
fn streets_section(
    ui: &mut egui::Ui,
    graph: &crate::sim::streets::StreetGraph,
    grid: &PatchGrid,
    params: &SimParams,
    state: &mut UiState,
    view: &mut ViewSettings,
) {
    ui.checkbox(&mut view.show_street_graph, "Draw the street graph");
    let nodes = graph.node_count();
    let degrees: Vec<usize> = graph.nodes().map(|(k, _)| graph.streets_at(k)).collect();
    let junctions = degrees.iter().filter(|d| **d >= 3).count();
    let share = |n: usize, of: usize| {
        if of == 0 {
            0.0
        } else {
            100.0 * n as f64 / of as f64
        }
    };
    let km: f64 = graph.edges().map(|(_, e)| e.length as f64).sum::<f64>() / 1000.0;
    ui.label(format!(
        "{nodes} nodes, {} streets, {km:.1} km",
        graph.edge_count()
    ));
    ui.label(format!(
        "dead ends {:.0} % of nodes; junctions {:.0} % 3-way, {:.0} % 4-way",
        share(degrees.iter().filter(|d| **d == 1).count(), nodes),
        share(degrees.iter().filter(|d| **d == 3).count(), junctions),
        share(degrees.iter().filter(|d| **d == 4).count(), junctions),
    ));
    ui.label(format!(
        "streets per node {:.2}",
        if nodes == 0 {
            0.0
        } else {
            degrees.iter().sum::<usize>() as f64 / nodes as f64
        }
    ));
    if ui
        .button("Measure circuity, blocks and density now")
        .on_hover_text("the figures of metrics.json (2,000 trips; takes a moment on a big city)")
        .clicked()
    {
        state.street_metrics = Some(crate::sim::city_metrics::measure(grid, graph, params, 0));
    }
    if let Some(m) = &state.street_metrics {
        let opt = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.0}"));
        ui.label(format!(
            "edge circuity {:.3}; trip circuity {}",
            m.streets.edge_circuity,
            m.streets
                .trip_circuity
                .map_or("n/a".into(), |t| format!("{t:.2}"))
        ));
        ui.label(format!(
            "{} blocks, median {} m²; {:.0} junctions per km²",
            m.blocks.count,
            opt(m.blocks.median_area_m2),
            m.streets.junctions_per_km2
        ));
        ui.label(format!(
            "density within 0.2 R / beyond 0.8 R: {}",
            m.density
                .centre_to_edge
                .map_or("n/a".into(), |r| format!("{r:.2}"))
        ));
    }
}

fn params_section(ui: &mut egui::Ui, p: &mut SimParams, baseline: &SimParams, state: &mut UiState) {
    if ui.button("Reset to the level's values").clicked() {
        *p = baseline.clone();
    }
    let origin = p.grid_origin;
    let mut fields = p.fields_mut();
    for (group, title) in [
        (ParamGroup::Agents, "Agents"),
        (ParamGroup::Roads, "Roads"),
        (ParamGroup::Developers, "Developers"),
        (ParamGroup::Value, "Value weights"),
        (ParamGroup::Departures, "Rules beyond the paper"),
        (ParamGroup::Primaries, "Primary roads"),
        (ParamGroup::LandUses, "Industry, parks, civic, cemeteries"),
        (ParamGroup::People, "People (statistics)"),
    ] {
        ui.strong(title);
        for f in fields.iter_mut().filter(|f| f.group == group) {
            if !f.live {
                ui.small(format!(
                    "{}: {} (fixed when the city was founded)",
                    f.label,
                    f.get()
                ));
                continue;
            }
            let (lo, hi, label) = (f.min, f.max, f.label);
            // Typed values are not clamped by egui: out-of-range ones are
            // clamped below, with a message saying so.
            let never = egui::SliderClamping::Never;
            match &mut f.slot {
                ParamSlot::U32(v) => ui.add(
                    egui::Slider::new(*v, lo as u32..=hi as u32)
                        .text(label)
                        .clamping(never),
                ),
                ParamSlot::U16(v) => ui.add(
                    egui::Slider::new(*v, lo as u16..=hi as u16)
                        .text(label)
                        .clamping(never),
                ),
                ParamSlot::F32(v) => {
                    ui.add(egui::Slider::new(*v, lo..=hi).text(label).clamping(never))
                }
                ParamSlot::Bool(v) => ui.checkbox(v, label),
            };
        }
    }
    drop(fields);
    ui.small(format!(
        "Grid origin {origin:?} (fixed when the city was founded)"
    ));
    let clamped = p.clamp_to_ranges();
    if !clamped.is_empty() {
        state.warn(format!("clamped {}", clamped.join("; ")));
    }
    if let Err(e) = p.validate() {
        ui.colored_label(egui::Color32::from_rgb(230, 90, 80), e);
    }
}

/// The statistics plots' points, rebuilt only when the history changes.
#[derive(Default)]
struct PlotCache {
    /// (city epoch, samples, kept rows) of the history the points were built from.
    built_from: Option<(u64, u64, usize)>,
    /// One series per plotted figure, in [`SERIES`] order.
    series: Vec<Vec<PlotPoint>>,
    /// The density profile: (ring middle m, mean density), then Clark's
    /// curve, and the fit's text; redrawn at most once a second.
    profile: (Vec<PlotPoint>, Vec<PlotPoint>, String),
    /// (city epoch, samples) and when the profile was last measured.
    profile_from: Option<((u64, u64), std::time::Instant)>,
    /// Standing buildings by age, bins of
    /// [`crate::sim::lot_metrics::AGE_BIN_TICKS`], measured with the profile.
    ages: Vec<u32>,
}

/// The figures plotted, read from a history row.
const SERIES: [fn(&StatsRow) -> f64; 10] = [
    |r| r.residents as f64,
    |r| r.jobs as f64,
    |r| r.residential_buildings as f64,
    |r| r.commercial_buildings as f64,
    |r| r.road_patches as f64,
    |r| r.mean_value as f64,
    |r| r.industrial_buildings as f64,
    |r| r.park_patches as f64 / 100.0,
    |r| r.civic_buildings as f64,
    |r| r.cemetery_patches as f64 / 100.0,
];

/// The colour of a use's lines in the plots (the palette's).
fn use_colour32(kind: LandUse) -> egui::Color32 {
    let [r, g, b] = crate::scene::palette::use_colour(kind);
    egui::Color32::from_rgb(r, g, b)
}

impl PlotCache {
    fn refresh(&mut self, history: &StatsHistory, epoch: u64) {
        let key = (epoch, history.samples, history.rows.len());
        if self.built_from == Some(key) {
            return;
        }
        self.built_from = Some(key);
        self.series = SERIES
            .iter()
            .map(|f| {
                history
                    .rows
                    .iter()
                    .map(|r| PlotPoint::new(r.tick as f64, f(r)))
                    .collect()
            })
            .collect();
    }

    fn points(&self, k: usize) -> PlotPoints<'_> {
        PlotPoints::Borrowed(&self.series[k])
    }
}

impl PlotCache {
    /// Measures the density profile again when the city moved on and a
    /// second has passed (a scan of the map, never per tick).
    fn refresh_profile(
        &mut self,
        grid: &PatchGrid,
        history: &StatsHistory,
        (epoch, now): (u64, u32),
    ) {
        let (key, tick) = ((epoch, history.samples), now);
        let now = std::time::Instant::now();
        if let Some((k, at)) = self.profile_from
            && (k == key || now.duration_since(at).as_secs_f32() < 1.0)
        {
            return;
        }
        self.profile_from = Some((key, std::time::Instant::now()));
        let lots = crate::sim::lot_metrics::lot_figures(grid, None, tick);
        self.ages = lots.age.histogram.counts;
        let d = crate::sim::city_metrics::density_figures(grid);
        let r = d.r_m as f64;
        let rings: Vec<PlotPoint> = d
            .rings
            .iter()
            .filter(|ring| ring.to_r.is_some())
            .filter_map(|ring| {
                let mid = (ring.from_r as f64 + 0.05) * r;
                ring.mean_density.map(|m| PlotPoint::new(mid, m))
            })
            .collect();
        let (curve, text) = match &d.clark {
            Some(c) => (
                (0..=20)
                    .map(|k| {
                        let x = r * k as f64 / 20.0;
                        PlotPoint::new(
                            x,
                            c.density_at_centre * (-c.gradient_per_km * x / 1000.0).exp(),
                        )
                    })
                    .collect(),
                format!(
                    "Clark's law: {:.1} at the centre, falling {:.2} per km (R² {:.2}); R {:.0} m",
                    c.density_at_centre, c.gradient_per_km, c.r2, r
                ),
            ),
            None => (Vec::new(), "too few buildings to fit".into()),
        };
        self.profile = (rings, curve, text);
    }
}

fn stats_section(
    ui: &mut egui::Ui,
    history: &StatsHistory,
    grid: Option<&PatchGrid>,
    cache: &mut PlotCache,
    (epoch, tick): (u64, u32),
) {
    cache.refresh(history, epoch);
    let series = |k: usize| cache.points(k);
    ui.label("People");
    Plot::new("population")
        .height(110.0)
        .legend(Legend::default())
        .show(ui, |plot| {
            plot.line(
                Line::new("residents", series(0)).color(egui::Color32::from_rgb(200, 60, 60)),
            );
            plot.line(Line::new("jobs", series(1)).color(egui::Color32::from_rgb(70, 110, 230)));
        });
    ui.label("Buildings and road length (km)");
    Plot::new("buildings")
        .height(110.0)
        .legend(Legend::default())
        .show(ui, |plot| {
            plot.line(
                Line::new("residential", series(2)).color(egui::Color32::from_rgb(200, 60, 60)),
            );
            plot.line(
                Line::new("commercial", series(3)).color(egui::Color32::from_rgb(70, 110, 230)),
            );
            plot.line(Line::new("industrial", series(6)).color(use_colour32(LandUse::Industrial)));
            plot.line(Line::new("roads, km x 100", series(4)).color(egui::Color32::GRAY));
        });
    ui.label("Public land: parks and cemeteries (ha), civic buildings");
    Plot::new("public")
        .height(90.0)
        .legend(Legend::default())
        .show(ui, |plot| {
            plot.line(Line::new("parks, ha", series(7)).color(use_colour32(LandUse::Park)));
            plot.line(
                Line::new("cemeteries, ha", series(9)).color(use_colour32(LandUse::Cemetery)),
            );
            plot.line(Line::new("civic buildings", series(8)).color(use_colour32(LandUse::Civic)));
        });
    ui.label("Mean land value of built patches");
    Plot::new("value").height(90.0).show(ui, |plot| {
        plot.line(Line::new("value", series(5)).color(egui::Color32::from_rgb(220, 200, 60)));
    });
    if let Some(grid) = grid {
        cache.refresh_profile(grid, history, (epoch, tick));
        ui.label("Net density by distance from the centre (m)");
        let (rings, curve, text) = &cache.profile;
        Plot::new("density_profile")
            .height(100.0)
            .legend(Legend::default())
            .show(ui, |plot| {
                plot.line(
                    Line::new("mean density", PlotPoints::Borrowed(rings))
                        .color(egui::Color32::from_rgb(200, 120, 60)),
                );
                plot.line(
                    Line::new("Clark's law", PlotPoints::Borrowed(curve))
                        .color(egui::Color32::LIGHT_GRAY),
                );
            });
        ui.small(text.as_str());
        ui.label("Buildings by age (bins of 1,000 ticks since built or rebuilt)");
        let bin = crate::sim::lot_metrics::AGE_BIN_TICKS as f64;
        let bars: Vec<egui_plot::Bar> = cache
            .ages
            .iter()
            .enumerate()
            .map(|(k, n)| egui_plot::Bar::new((k as f64 + 0.5) * bin, *n as f64).width(bin * 0.9))
            .collect();
        Plot::new("ages").height(90.0).show(ui, |plot| {
            plot.bar_chart(
                egui_plot::BarChart::new("buildings", bars)
                    .color(egui::Color32::from_rgb(214, 110, 60)),
            );
        });
    }
}

fn inspector_section(
    ui: &mut egui::Ui,
    state: &UiState,
    grid: &PatchGrid,
    params: &SimParams,
    layout: &CityLayout,
    now: u32,
) {
    let Some(p) = state.inspected.or(state.hovered) else {
        ui.label("Point at the terrain (click with Inspect to pin a patch).");
        return;
    };
    let Some(r) = inspect(grid, params, layout, p) else {
        return;
    };
    let pinned = if state.inspected == Some(p) {
        " (pinned)"
    } else {
        ""
    };
    ui.strong(format!("Patch ({}, {}){pinned}", p.x, p.y));
    egui::Grid::new("patch").striped(true).show(ui, |ui| {
        let mut row = |k: &str, v: String| {
            ui.label(k);
            ui.label(v);
            ui.end_row();
        };
        row(
            "elevation",
            format!(
                "{:.1} m{}",
                r.elevation,
                if r.water { " (water)" } else { "" }
            ),
        );
        row(
            "land use",
            if r.town_hall {
                "civic (the town hall)".into()
            } else {
                r.land_use.name().to_string()
            },
        );
        row("density", r.density.to_string());
        let people = match r.land_use {
            LandUse::Residential => {
                format!(
                    "{:.1} residents",
                    r.density as f32 * params.residents_per_density
                )
            }
            LandUse::Commercial => {
                format!("{:.1} jobs", r.density as f32 * params.jobs_per_density)
            }
            LandUse::Industrial => format!(
                "{:.1} jobs",
                r.density as f32 * params.industrial_jobs_per_density
            ),
            _ => "none".into(),
        };
        row("people on the patch", people);
        let walk = |m: Option<f32>, limit: f32| match m {
            Some(m) if m <= limit => format!("{m:.0} m"),
            _ => format!("beyond {limit:.0} m"),
        };
        row("walk to a park", walk(r.park_walk_m, params.park_walk_m));
        row(
            "walk to a school",
            walk(r.school_walk_m, params.school_walk_m),
        );
        row("value now", format!("{:.3}", r.value));
        row(
            "road",
            format!(
                "{:?}, nearest {} patches",
                r.road,
                if r.road_distance == u16::MAX {
                    "far".into()
                } else {
                    r.road_distance.to_string()
                }
            ),
        );
        row("zone", format!("{:?}", r.zone));
        row(
            "honey",
            format!("residential {}, commercial {}", r.honey[0], r.honey[1]),
        );
        row("last raised at tick", r.tick_built.to_string());
        if let Some((built, rebuilt, form)) = r.building {
            row("building", format!("{form:?}"));
            row(
                "age",
                if rebuilt > built {
                    format!(
                        "{} ticks (first built at {built}, rebuilt at {rebuilt})",
                        now.saturating_sub(rebuilt)
                    )
                } else {
                    format!("{} ticks (built at {built})", now.saturating_sub(built))
                },
            );
        }
        row(
            "lot",
            match r.lot {
                Some(l) => format!(
                    "#{}: {:.0} m², frontage {:.0} m, aspect {:.1}{}",
                    l.id,
                    l.area_m2,
                    l.frontage_m,
                    l.aspect,
                    if l.built { "" } else { " (vacant)" }
                ),
                None => "none".into(),
            },
        );
    });
    ui.label("Value terms if built as:");
    egui::Grid::new("terms").striped(true).show(ui, |ui| {
        ui.strong("term");
        ui.strong("residential");
        ui.strong("commercial");
        ui.strong("industrial");
        ui.end_row();
        let (a, b, c) = (r.residential, r.commercial, r.industrial);
        for (name, x, y, z) in [
            ("water", a.water, b.water, c.water),
            ("elevation", a.elevation, b.elevation, c.elevation),
            ("slope", a.slope, b.slope, c.slope),
            (
                "road density",
                a.road_density,
                b.road_density,
                c.road_density,
            ),
            (
                "road proximity",
                a.road_proximity,
                b.road_proximity,
                c.road_proximity,
            ),
            ("accessibility", a.access, b.access, c.access),
            ("neighbours", a.cluster, b.cluster, c.cluster),
            ("disparity", a.disparity, b.disparity, c.disparity),
            ("demand", a.demand, b.demand, c.demand),
            ("zone", a.zone, b.zone, c.zone),
            ("honey", a.honey, b.honey, c.honey),
            ("nuisance", a.nuisance, b.nuisance, c.nuisance),
            ("parks near", a.amenity, b.amenity, c.amenity),
            ("primary near", a.primary, b.primary, c.primary),
            ("flat ground", a.flat, b.flat, c.flat),
            ("total", a.total(), b.total(), c.total()),
        ] {
            ui.label(name);
            ui.label(format!("{x:+.3}"));
            ui.label(format!("{y:+.3}"));
            ui.label(format!("{z:+.3}"));
            ui.end_row();
        }
    });
}
