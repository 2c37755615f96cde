//! Statistics over many rooms' triplets (`hierrel triplets stats`).

use crate::triplet::Kind;
use crate::RoomTriplets;
use std::fmt::Write;

fn summary(v: &[usize]) -> (f64, usize, usize) {
    let n = v.len().max(1) as f64;
    (v.iter().sum::<usize>() as f64 / n, v.iter().copied().min().unwrap_or(0), v.iter().copied().max().unwrap_or(0))
}

/// A markdown report: triplets per room by kind, regions, and every degenerate or
/// special case met.
pub fn report(rooms: &[RoomTriplets]) -> String {
    let mut out = String::new();
    let n = rooms.len();
    let _ = writeln!(out, "# Triplets over {n} rooms\n\n| per room | mean | min | max |\n|---|---:|---:|---:|");
    let mut row = |name: &str, v: Vec<usize>| {
        let (m, lo, hi) = summary(&v);
        let _ = writeln!(out, "| {name} | {m:.2} | {lo} | {hi} |");
    };
    row("regions", rooms.iter().map(|r| r.regions.len()).collect());
    row("objects per region", rooms.iter().flat_map(|r| r.regions.iter().map(|g| g.members.len())).collect());
    row("noise objects (in no region)", rooms.iter().map(|r| r.counters.noise_objects).collect());
    for k in [Kind::O2R, Kind::O2O, Kind::C2C] {
        row(&format!("{k:?} triplets"), rooms.iter().map(|r| r.count(k)).collect());
    }
    let total = |f: &dyn Fn(&RoomTriplets) -> usize| rooms.iter().map(f).sum::<usize>();
    let rooms_with = |f: &dyn Fn(&RoomTriplets) -> usize| rooms.iter().filter(|r| f(r) > 0).count();
    let share = |k: usize| 100.0 * k as f64 / n.max(1) as f64;
    let unconnected = |r: &RoomTriplets| r.counters.o2o.unconnected_wdt;
    let uncovered = |r: &RoomTriplets| r.counters.o2o.uncovered;
    let _ = writeln!(out, "\n| case | objects / items | rooms | share of rooms |\n|---|---:|---:|---:|");
    let mut case = |name: &str, f: &dyn Fn(&RoomTriplets) -> usize| {
        let k = rooms_with(f);
        let _ = writeln!(out, "| {name} | {} | {k} | {:.1} % |", total(f), share(k));
    };
    case("objects unconnected by WDT (before point links)", &unconnected);
    case("objects linked by point links", &|r| r.counters.o2o.point_linked);
    case("objects without an O2O triangle (after)", &uncovered);
    case("regions with virtual nodes (2 objects or collinear)", &|r| r.counters.o2o.virtual_regions);
    case("objects sharing a centroid", &|r| r.counters.o2o.coincident);
    case("regions padded (degenerate rectangle)", &|r| r.counters.padded_regions);
    case("O2R triangles dropped (angle > limit or degenerate)", &|r| r.counters.o2r_dropped);
    case("O2O triangles dropped as degenerate", &|r| r.counters.o2o.degenerate_dropped);
    case("C2C triples skipped (overlapping boxes)", &|r| r.counters.c2c_overlapping_triples);
    case("C2C crossing vertices (inner ring split at a box edge)", &|r| r.counters.c2c_crossings);
    case("C2C constraints refused (degenerate triples)", &|r| r.counters.c2c_refused_constraints);
    out
}
