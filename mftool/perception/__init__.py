"""Perception (floor 2): support planes, segmentation, tool tracking, hands, keyframes and keypoints from RGB-D."""
