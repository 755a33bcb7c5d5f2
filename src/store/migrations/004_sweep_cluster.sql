-- A sweep run on a cluster: its plan directory and, once submitted, the job id (JSON), so that a
-- restarted server follows the same job instead of submitting again.
ALTER TABLE sweeps ADD COLUMN cluster TEXT;
