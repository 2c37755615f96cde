//! # hierrel-relations
//!
//! The paper's hierarchical relational triplets (Sec. "Hierarchical Relational
//! Triplets Extraction"), extracted once per training room, without libtorch:
//!
//! 1. functional regions by DBSCAN over `m_ij = d_ij + λ_giou (1 − GIoU)` ([`regions`]);
//! 2. O2R: each region's dominant object joined to its rectangle's corners ([`o2r`]);
//! 3. O2O: triangles of object centroids per region, by 2-NN, Delaunay, weighted
//!    Delaunay, or weighted Delaunay with point links (default) ([`o2o`]);
//! 4. C2C: constrained-Delaunay tessellation between three boxes, split where the
//!    inner ring crosses a box ([`c2c`]).
//!
//! Triplets hold [`triplet::Vertex`] references (centroid, box corner, region corner,
//! virtual node, segment crossing), so a loss can rebuild every triangle from a denoised layout with
//! [`triplet::Layout::triangle`]. [`cache`] stores them next to a data set;
//! [`draw`] pictures them; [`stats`] summarises them.

pub mod c2c;
pub mod cache;
pub mod draw;
pub mod o2o;
pub mod o2r;
pub mod regions;
pub mod stats;
pub mod triplet;

use hierrel_scene::{Scene, SceneObject};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use triplet::{Kind, Layout, Region, Triplet, Vertex};

/// Triangles smaller than this (square metres) are degenerate and never output.
pub const MIN_AREA: f64 = 1e-6;
/// A region whose centroids span less than this (metres) along an axis is padded
/// along it (see [`Region::pad`]).
pub const DEGENERATE_EXTENT: f64 = 0.05;

/// The O2O construction (the paper's Table "triangulation methods for O2O").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum O2oMethod {
    /// Each object with its two nearest neighbours.
    TwoNearest,
    /// Delaunay triangulation of the centroids.
    Delaunay,
    /// Weighted Delaunay (regular) triangulation, weight = product of half-extents.
    WeightedDelaunay,
    /// Weighted Delaunay plus point links for the objects it leaves out (default).
    #[default]
    PointLinks,
}

impl std::str::FromStr for O2oMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "two-nearest" | "2nn" => Ok(Self::TwoNearest),
            "delaunay" | "dt" => Ok(Self::Delaunay),
            "weighted-delaunay" | "wdt" => Ok(Self::WeightedDelaunay),
            "point-links" | "pl" => Ok(Self::PointLinks),
            _ => Err(format!("unknown O2O method '{s}': expected 2nn, dt, wdt or point-links")),
        }
    }
}

/// Extraction parameters; the defaults are the paper's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TripletConfig {
    /// DBSCAN radius over the metric (paper: 1.8).
    pub eps: f64,
    /// DBSCAN minimum samples, the point itself included (paper: 2).
    pub min_samples: usize,
    /// GIoU weight in the metric (paper: 0.02).
    pub lambda_giou: f64,
    /// Use the squared centroid distance in the metric (the paper's formula writes
    /// `‖p_i − p_j‖²`, its text says "Euclidean distance"; default: the distance).
    pub squared_distance: bool,
    /// How each region's O2O triangles are built (paper: weighted Delaunay with point
    /// links).
    pub o2o: O2oMethod,
    /// O2R triangles with an interior angle above this are dropped (paper: 160°).
    pub max_o2r_angle_deg: f64,
    /// Extract C2C triplets, between the object triples of each region's O2O
    /// triangles; `false` leaves C2C out.
    pub c2c: bool,
}

impl Default for TripletConfig {
    fn default() -> Self {
        Self {
            eps: 1.8,
            min_samples: 2,
            lambda_giou: 0.02,
            squared_distance: false,
            o2o: O2oMethod::PointLinks,
            max_o2r_angle_deg: 160.0,
            c2c: true,
        }
    }
}

/// Counters of the degenerate and special cases met in one room.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    /// Objects DBSCAN put in no region (the length of [`RoomTriplets::noise`]).
    pub noise_objects: usize,
    /// Regions whose rectangle was padded because their centroids span under
    /// [`DEGENERATE_EXTENT`] along an axis.
    pub padded_regions: usize,
    /// O2R triangles dropped over all regions: an interior angle above
    /// `max_o2r_angle_deg`, or an area under [`MIN_AREA`].
    pub o2r_dropped: usize,
    /// The O2O construction's counters, summed over the regions (flattened into this
    /// object in JSON).
    #[serde(flatten)]
    pub o2o: o2o::O2oCounters,
    /// Distinct object triples taken from the O2O triangles for C2C (0 with `c2c` off).
    pub c2c_triples: usize,
    /// Of those, triples without C2C triplets because two of their footprints overlap.
    pub c2c_overlapping_triples: usize,
    /// C2C crossing vertices: inner-ring edges split where they cross a box edge
    /// (or another inner-ring edge).
    pub c2c_crossings: usize,
    /// C2C constraints the triangulation refused (numerically degenerate triples).
    pub c2c_refused_constraints: usize,
}

/// All triplets of one room.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoomTriplets {
    /// Id of the room ([`Scene::id`]).
    pub room: String,
    /// Its functional regions; [`Triplet::region`] indexes this list.
    pub regions: Vec<Region>,
    /// Objects in no region (DBSCAN noise).
    pub noise: Vec<u16>,
    /// Every triplet, sorted by kind (O2R, O2O, C2C), then by region.
    pub triplets: Vec<Triplet>,
    /// The degenerate and special cases met while extracting them.
    pub counters: Counters,
}

impl RoomTriplets {
    /// The triplets of one kind, in stored order.
    pub fn of_kind(&self, kind: Kind) -> impl Iterator<Item = &Triplet> {
        self.triplets.iter().filter(move |t| t.kind == kind)
    }
    /// Number of triplets of one kind.
    pub fn count(&self, kind: Kind) -> usize {
        self.of_kind(kind).count()
    }
}

/// WDT weight of an object: the product of its half-extents.
pub fn wdt_weight(o: &SceneObject) -> f64 {
    o.size.iter().map(|s| *s as f64).product()
}

/// Most objects a room may hold for triplet extraction (the largest room type holds
/// 21; DBSCAN and the triangulations grow quadratically and beyond, so a room of
/// thousands of objects would not finish).
pub const MAX_OBJECTS: usize = 256;

impl TripletConfig {
    /// Its numbers: the field and what was expected, else `Ok`.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.eps.is_finite() && self.eps > 0.0 && self.eps <= 100.0) {
            return Err(format!("eps: expected a DBSCAN radius above 0 and at most 100, found {}", self.eps));
        }
        if !(1..=MAX_OBJECTS).contains(&self.min_samples) {
            return Err(format!("min_samples: expected 1 to {MAX_OBJECTS}, found {}", self.min_samples));
        }
        if !(self.lambda_giou.is_finite() && (0.0..=100.0).contains(&self.lambda_giou)) {
            return Err(format!("lambda_giou: expected 0 to 100, found {}", self.lambda_giou));
        }
        if !(self.max_o2r_angle_deg > 0.0 && self.max_o2r_angle_deg <= 180.0) {
            return Err(format!("max_o2r_angle_deg: expected (0, 180] degrees, found {}", self.max_o2r_angle_deg));
        }
        Ok(())
    }
}

/// [`extract`] after checking `cfg` and the room's size ([`MAX_OBJECTS`]).
pub fn try_extract(scene: &Scene, cfg: &TripletConfig) -> Result<RoomTriplets, String> {
    cfg.validate()?;
    if scene.objects.len() > MAX_OBJECTS {
        return Err(format!(
            "room '{}': {} objects; triplet extraction takes rooms of at most {MAX_OBJECTS} (the largest room type holds 21)",
            scene.id,
            scene.objects.len()
        ));
    }
    Ok(extract(scene, cfg))
}

/// Extracts every triplet of one room.
pub fn extract(scene: &Scene, cfg: &TripletConfig) -> RoomTriplets {
    let objects = &scene.objects;
    let layout = Layout::from_objects(objects);
    let boxes: Vec<_> = objects.iter().map(|o| o.footprint()).collect();
    let weights: Vec<f64> = objects.iter().map(wdt_weight).collect();
    let (regions, noise) = regions::regions(objects, cfg);
    let mut counters = Counters { noise_objects: noise.len(), ..Default::default() };
    counters.padded_regions = regions.iter().filter(|r| r.pad != [0.0, 0.0]).count();
    let mut triplets = Vec::new();
    for (ri, r) in regions.iter().enumerate() {
        let ri = ri as u16;
        let (o2r, dropped) = o2r::region_o2r(r, ri, &layout, &regions, cfg.max_o2r_angle_deg);
        counters.o2r_dropped += dropped;
        triplets.extend(o2r);
        let o2o = o2o::region_o2o(r, ri, &layout, &weights, cfg.o2o, &mut counters.o2o);
        if cfg.c2c {
            let mut triples: BTreeSet<[u16; 3]> = BTreeSet::new();
            for t in &o2o {
                if let [Vertex::Centroid(a), Vertex::Centroid(b), Vertex::Centroid(c)] = t.v {
                    let mut k = [a, b, c];
                    k.sort_unstable();
                    if k[0] != k[1] && k[1] != k[2] {
                        triples.insert(k);
                    }
                }
            }
            for k in triples {
                counters.c2c_triples += 1;
                match c2c::triple_c2c(k, &boxes, &layout, ri) {
                    Some(c2c) => {
                        counters.c2c_crossings += c2c.crossings;
                        counters.c2c_refused_constraints += c2c.refused_constraints;
                        triplets.extend(c2c.triplets);
                    }
                    None => counters.c2c_overlapping_triples += 1,
                }
            }
        }
        triplets.extend(o2o);
    }
    triplets.sort_by_key(|t| (t.kind, t.region));
    RoomTriplets { room: scene.id.clone(), regions, noise, triplets, counters }
}

#[cfg(test)]
mod tests;
