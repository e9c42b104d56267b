<scene version="3.0.0">
    <default name="spp" value="16"/>
    <sensor type="perspective">
        <sampler type="independent">
            <integer name="sample_count" value="$count"/>
        </sampler>
    </sensor>
</scene>
