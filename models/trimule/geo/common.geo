// common.geo -- shared settings and a face-selection macro for the TriMule part geometries.
// Included by every part file. Units: mm. Mesh: 10-node tetrahedra (curved, on the CAD),
// MSH 4.1 binary, only physical entities saved. Deterministic: one thread, fixed seed,
// fixed algorithms (Frontal-Delaunay 2D, Delaunay 3D).
SetFactory("OpenCASCADE");
General.NumThreads = 1;
Mesh.RandomSeed = 1;
Mesh.Algorithm = 6;
Mesh.Algorithm3D = 1;
Mesh.ElementOrder = 2;
Mesh.SecondOrderLinear = 0;
Mesh.HighOrderOptimize = 1;
Mesh.Optimize = 1;
Mesh.Binary = 1;
Mesh.MshFileVersion = 4.1;
Mesh.SaveAll = 0;
// Size control: each part sets its characteristic length h (mm); sf scales it
// (mesh.sh: sf = 1 fine, sf > 1 coarse). Curvature refinement: nc elements per 2*pi
// (Mesh.MeshSizeFromCurvature), so small bores keep a round shape.
If (!Exists(sf))
  sf = 1;
EndIf
If (!Exists(nc))
  nc = 6;
EndIf
Mesh.MeshSizeFromCurvature = nc;
ee = 0.01; // selection tolerance (mm)

// CylSel: the cylindrical faces of radius cr about the axis ca (0 = x, 1 = y, 2 = z) through
// the point (cx, cy, cz), spanning the axial interval [t0, t1] relative to that point.
// A face is kept if its bounding box lies in the cylinder's box, has an axial extent
// (excludes end annuli and other faces normal to the axis) and reaches radius cr (excludes
// smaller coaxial bores).
// Result: list sel(). NOTE: write "Call CylSel;" on a line of its own (gmsh runs the macro
// only after the rest of the calling line has been parsed).
Macro CylSel
  c_() = {cx, cy, cz};
  lo_() = {cx - cr - ee, cy - cr - ee, cz - cr - ee};
  hi_() = {cx + cr + ee, cy + cr + ee, cz + cr + ee};
  lo_(ca) = c_(ca) + t0 - ee;
  hi_(ca) = c_(ca) + t1 + ee;
  cand_() = Surface In BoundingBox{lo_(0), lo_(1), lo_(2), hi_(0), hi_(1), hi_(2)};
  sel() = {};
  If (#cand_() > 0)
    For k_ In {0:#cand_() - 1}
      b_() = BoundingBox Surface{cand_(k_)};
      ax_ = b_(3 + ca) - b_(ca);
      rm_ = 0;
      For d_ In {0:2}
        If (d_ != ca)
          rm_ = Max(rm_, Max(Fabs(b_(d_) - c_(d_)), Fabs(b_(3 + d_) - c_(d_))));
        EndIf
      EndFor
      If (ax_ > 0.5 && rm_ > cr - 0.5)
        sel() += cand_(k_);
      EndIf
    EndFor
  EndIf
Return
