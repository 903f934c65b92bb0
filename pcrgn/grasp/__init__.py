"""Grasp detection behind one interface (`detector`), chosen by name (`registry`): antipodal
sampling on a cloud with normals, the learned network (`learned/`) and the Contact-GraspNet peer;
the object labels (`labels/`) and the dataset (`dataset/`) the network learns from; and which
grasps also hold in physics (`physical`)."""
