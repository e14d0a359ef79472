//! BVH reading and writing: BVH text to a Motion artifact and chosen frames back to BVH.
