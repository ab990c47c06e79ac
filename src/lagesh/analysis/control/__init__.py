"""Active shimmy control: controller designs, their figures of merit, and the envelope."""
